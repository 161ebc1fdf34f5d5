"""Benchmark: our routes against the engines a user would pick instead, on the same samples
(``motionbase bench``).

One process, one sample set per section, every contender timed over ``repeats`` runs (minimum,
median, maximum and interquartile spread of the time per sample; throughput and ratios from the
medians), then checked against the others, so that a fast wrong answer cannot win. One module per
capability it times: :mod:`.dynamics` (kinematics, leg forces and forward dynamics of the paper's
machine, against bare Pinocchio and MuJoCo), :mod:`.workspace`, :mod:`.cueing`, :mod:`.control`,
:mod:`.identification`, :mod:`.sweep`, :mod:`.stewart6`, :mod:`.live`; :mod:`.run` runs them,
:mod:`.report` prints the result, :mod:`.readme` writes the README's speed table from result files.
"""

from .common import SPEC_LIMITS, BenchmarkError
from .report import format_benchmark
from .run import run_benchmark
from .targets import TARGETS

__all__ = ["run_benchmark", "format_benchmark", "BenchmarkError", "TARGETS", "SPEC_LIMITS"]
