"""The toy's part ``workspace``: the Stewart platform's, under the toy's name."""

from motionbase.machines.stewart6 import workspace as _base

LABEL = "a toy6 machine"
SHORT = "the toy machine"


def __getattr__(name):
    return getattr(_base, name)
