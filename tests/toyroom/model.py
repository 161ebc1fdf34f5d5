from motionbase.machines.base import MachineModel
from motionbase.machines.stewart6.model import Room


def machine_model(params, machine=None):
    from . import machine as declare

    return MachineModel(machine if machine is not None else (lambda: declare(params)), Room(params))
