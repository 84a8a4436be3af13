"""ftnav: navigation stack and simulator for differential-drive wheeled mobile robots.

The data flows ``world -> sensors -> perception -> planning -> control -> diagnosis -> sim
-> metrics / viz / cli``; each stage is a subpackage (see ``docs/architecture.md``). The
top-level names are imported on first use:

>>> import ftnav
>>> result = ftnav.run(ftnav.load_scenario("paper_exp1"), seed=0)
>>> result.outcome, round(ftnav.compute_metrics(result)["path_length_m"], 2) > 0
('goal_reached', True)
"""

from ftnav.lazy import lazy_exports

__version__ = "0.1.0"

_EXPORTS = {
    "load_scenario": "ftnav.scenario",
    "Scenario": "ftnav.scenario",
    "run": "ftnav.sim.loop",
    "Simulator": "ftnav.sim.loop",
    "RunResult": "ftnav.sim.loop",
    "RunLog": "ftnav.sim.log",
    "compute_metrics": "ftnav.metrics",
    "make_navigator": "ftnav.control.registry",
    "register_navigator": "ftnav.control.registry",
    "navigator_names": "ftnav.control.registry",
    "Command": "ftnav.control.base",
    "Observation": "ftnav.control.base",
    "NavContext": "ftnav.control.base",
    "Navigator": "ftnav.control.base",
    "check_navigator": "ftnav.control.base",
    "config_dataclass": "ftnav.config",
    "ConfigError": "ftnav.config",
    "FtnavError": "ftnav.errors",
    "InputError": "ftnav.errors",
    "ScenarioError": "ftnav.errors",
    "PlanningError": "ftnav.errors",
}
__all__ = ["__version__", *sorted(_EXPORTS)]
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
