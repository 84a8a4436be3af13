"""ftnav: navigation stack and simulator for differential-drive wheeled mobile robots.

The data flows ``world -> sensors -> perception -> planning -> control -> diagnosis -> sim
-> metrics / viz / cli``; each stage is a subpackage.
"""

__version__ = "0.1.0"
