"""Polling waits with a deadline (used by the demo, the benchmarks and the test harness)."""

import time


def wait_until(predicate, timeout, what, period=0.01, error=TimeoutError):
    """
    Poll ``predicate()`` until it is truthy; raise ``error`` naming ``what`` after ``timeout``.

    Parameters
    ----------
    predicate : callable
        Called with no arguments every ``period`` s.
    timeout : float
        Seconds before giving up.
    what : str
        What is awaited, for the error message.
    period : float
        Seconds between two calls.
    error : type
        Exception class raised on timeout (``TimeoutError``).

    Returns
    -------
    object
        The first truthy value of ``predicate()``.

    Raises
    ------
    error
        ``'timed out after <timeout> s waiting for <what>'``.

    """
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise error(f'timed out after {timeout:.1f} s waiting for {what}')
        time.sleep(period)
