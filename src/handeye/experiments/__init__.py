"""The paper's experiments (section 5) reproduced in simulation, one module per table or figure:
:mod:`.table1` (random views vs the star scheme), :mod:`.sweeps` (figures 4-6: N, r, |Pc|),
:mod:`.fig7` (refinement from the scheme's Tsai solution). :mod:`.common` holds the setup, the
noise models and the metrics; ``handeye reproduce`` is the command line; the results and
verdicts are in ``docs/reproduction.md``."""

from handeye.experiments.fig7 import run_fig7
from handeye.experiments.sweeps import SWEEPS, run_sweep
from handeye.experiments.table1 import run_table1

__all__ = ["SWEEPS", "run_fig7", "run_sweep", "run_table1"]
