"""ftnav.sim: the closed loop, its recorder and the run log."""

from ftnav.lazy import lazy_exports

_EXPORTS = {
    "Simulator": "ftnav.sim.loop",
    "RunResult": "ftnav.sim.loop",
    "run": "ftnav.sim.loop",
    "limit_wheels": "ftnav.sim.loop",
    "OUTCOMES": "ftnav.sim.loop",
    "StepRecord": "ftnav.sim.record",
    "EpisodeRecorder": "ftnav.sim.record",
    "run_metadata": "ftnav.sim.record",
    "RunLog": "ftnav.sim.log",
    "make_diagnoser": "ftnav.sim.factory",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
