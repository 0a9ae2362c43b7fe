"""A helper rclpy node in a private context, spun by a background thread (demo, benchmarks)."""

import threading


class BackgroundNode:
    """
    An rclpy node in its own ``Context``, spun by a ``SingleThreadedExecutor`` in a thread.

    Parameters
    ----------
    name : str
        Node name.
    domain_id : int
        ROS domain of the private context.

    Attributes
    ----------
    context, node, executor
        The rclpy objects (create subscriptions, publishers, clients on ``node``).

    """

    def __init__(self, name, domain_id):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while not self._stop.is_set() and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: B902 - shutdown races end the loop
                if self._stop.is_set() or not self.context.ok():
                    break
                raise

    def now_ns(self):
        """Return the node clock's time (ns)."""
        return self.node.get_clock().now().nanoseconds

    def call_trigger(self, service, timeout=30.0, error=RuntimeError):
        """
        Call a ``std_srvs/Trigger`` service and wait for the answer.

        Parameters
        ----------
        service : str
            Service name.
        timeout : float
            Seconds to wait for the service and for its answer (at most 20 s for the
            service to appear).
        error : type
            Exception class raised when the service is missing or does not answer.

        Returns
        -------
        (bool, str)
            ``success`` and ``message`` of the response.

        """
        from std_srvs.srv import Trigger
        client = self.node.create_client(Trigger, service)
        try:
            if not client.wait_for_service(timeout_sec=min(timeout, 20.0)):
                raise error(f'service {service} is not available')
            done = threading.Event()
            future = client.call_async(Trigger.Request())
            future.add_done_callback(lambda _f: done.set())
            if not done.wait(timeout):
                raise error(f'{service} did not answer within {timeout:.0f} s')
            result = future.result()
            return result.success, result.message
        finally:
            self.node.destroy_client(client)

    def shutdown(self):
        """Stop spinning, destroy the node and shut the context down."""
        self._stop.set()
        self._thread.join(timeout=5)
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.try_shutdown()
