"""Finding case records by task and parameters: the one look-up every study uses.

A record (see :mod:`.cases`) has ``task`` (the task function's name), ``params`` and
``result``.  A parameter given to :func:`select` matches when the record's ``params`` hold
it, or its ``params["scene_args"]`` do (so ``l0=2e-3`` finds a scene's spacing).
"""
_MISSING = object()


def _value(params: dict, key: str):
    if key in params:
        return params[key]
    return params.get("scene_args", {}).get(key, _MISSING)


def matches(record: dict, task: str | None = None, **params) -> bool:
    """True if ``record`` is of ``task`` (any if None) and holds every given parameter."""
    if task is not None and record["task"] != task:
        return False
    return all(_value(record["params"], k) == v for k, v in params.items())


def select(records, task: str | None = None, **params) -> list:
    """All records of ``task`` holding the given parameters, in order."""
    return [r for r in records if matches(r, task, **params)]


def find(records, task: str | None = None, **params) -> dict:
    """The first record of ``task`` holding the given parameters; LookupError if there is none."""
    for r in records:
        if matches(r, task, **params):
            return r
    raise LookupError(f"no record of task {task!r} with {params}")
