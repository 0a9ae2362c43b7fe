"""
Services answered later, and work handed back to the executor thread, for any executor.

``~/fit`` (model) and ``~/train`` (policy) run for seconds on a worker thread while the
node keeps serving. They used to be coroutine callbacks awaiting a ``Future`` that a
guard condition woke; ``rclpy.experimental.EventsExecutor`` supports neither (it
raises ``Guard conditions not supported`` and sends a coroutine's return value as the
response). The two pieces here work with it and with the ``SingleThreadedExecutor``:

- :func:`create_deferred_service`: a callback may return a :class:`Deferred` instead of
  the response; the request header is kept and :meth:`Deferred.answer` sends the
  response whenever it is given. Both executors end a service call with
  ``service.send_response(response, header)``, which this wraps.
- :func:`call_on_executor`: run a function on the node's executor thread (its
  ``create_task`` is thread-safe and wakes the executor in both implementations), so a
  worker thread's result is served by the thread that runs every other callback.
"""

import threading


class Deferred:
    """
    A service response given after the callback returned.

    Return it from a callback of :func:`create_deferred_service`; call :meth:`answer`
    once, from any thread, with the filled response.
    """

    def __init__(self):
        self._lock = threading.Lock()
        self._send = None
        self._response = None
        self._answered = False

    def _bind(self, send):
        with self._lock:
            if self._response is None:
                self._send = send
                return
            response, self._response = self._response, None
        send(response)

    def answer(self, response):
        """
        Send ``response`` (now, or as soon as the executor hands over the request header).

        Parameters
        ----------
        response : service Response message
            The filled response.

        Raises
        ------
        RuntimeError
            If the call was already answered.

        """
        with self._lock:
            if self._answered:
                raise RuntimeError('this service call was already answered')
            self._answered = True
            send = self._send
            if send is None:
                self._response = response
                return
        send(response)

    @property
    def answered(self):
        """Return True once :meth:`answer` was called."""
        return self._answered


def create_deferred_service(node, srv_type, name, callback, **kwargs):
    """
    Create a service whose callback may return a :class:`Deferred`.

    Parameters
    ----------
    node : rclpy.node.Node
        Owner of the service.
    srv_type : type
        Service type, e.g. ``std_srvs.srv.Trigger``.
    name : str
        Service name (relative names as ``create_service``).
    callback : callable
        ``callback(request, response)`` returning the response or a :class:`Deferred`.
    **kwargs
        Forwarded to ``node.create_service`` (``qos_profile``, ``callback_group``).

    Returns
    -------
    rclpy.service.Service

    """
    service = node.create_service(srv_type, name, callback, **kwargs)
    send = service.send_response

    def send_response(response, header):
        if isinstance(response, Deferred):
            response._bind(lambda answer: send(answer, header))
        else:
            send(response, header)

    # Both executors look the method up on the instance for every call.
    service.send_response = send_response
    return service


def call_on_executor(node, function, *args):
    """
    Run ``function(*args)`` on the thread that spins ``node``'s executor.

    Parameters
    ----------
    node : rclpy.node.Node
        A node added to an executor (else ``function`` runs here, now).
    function : callable
        Called with ``args``; its return value is ignored.
    *args
        Positional arguments.

    """
    executor = node.executor
    if executor is None:
        function(*args)
        return
    executor.create_task(function, *args)
