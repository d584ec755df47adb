"""Hypothesis profiles. CI (the default) runs a fixed set of examples, so a failure there fails
the same way on the next run and on any machine; ``HYPOTHESIS_PROFILE=explore`` searches afresh
with many more examples (by hand, when changing what the property tests cover)."""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, database=None)
settings.register_profile("explore", max_examples=1500, database=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
