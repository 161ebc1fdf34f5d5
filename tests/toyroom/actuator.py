"""The toy's part ``actuator``: the Stewart platform's."""

from motionbase.machines.stewart6 import actuator as _base


def __getattr__(name):
    return getattr(_base, name)
