"""The toy's part ``viewer``: the Stewart platform's."""

from motionbase.machines.stewart6 import viewer as _base


def __getattr__(name):
    return getattr(_base, name)
