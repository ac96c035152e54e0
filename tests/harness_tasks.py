"""Trivial task functions for the harness tests, in a module light enough for worker processes."""
import os
import time


def square(x: float, sleep: float = 0.0) -> dict:
    time.sleep(sleep)
    return {"x": x, "square": x * x, "nan": float("nan"), "pid": os.getpid()}


def die(code: int = 9) -> dict:
    """A task whose process dies (as one killed for memory would)."""
    os._exit(code)
