"""Test-wide settings: hypothesis runs derandomized under CI (the same examples every run, so a
red CI is reproducible); locally it explores new examples each time."""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None, print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
