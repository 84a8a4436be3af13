"""Test-wide settings.

Hypothesis runs **derandomized by default**, on a user's laptop exactly as in CI: the same
examples every run, no example database, so a fresh clone is green or red the same way
everywhere. Exploration is opt-in::

    FTNAV_HYPOTHESIS=explore make test        # new random examples, failures saved locally
    pytest --hypothesis-profile=explore ...   # the same through hypothesis' own option

A failure found while exploring is added to its test as an explicit ``@example`` (a regression
case that then runs every time), never left in a local database only.
"""

import os

from hypothesis import settings

settings.register_profile("default", derandomize=True, database=None, deadline=None, print_blob=True)
settings.register_profile("explore", deadline=None, print_blob=True, max_examples=500)
# "ci" is kept as a name for the default so that older instructions keep working
settings.register_profile("ci", parent=settings.get_profile("default"))
settings.load_profile(os.environ.get("FTNAV_HYPOTHESIS", "default"))
