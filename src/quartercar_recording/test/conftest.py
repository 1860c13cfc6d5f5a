import os
import tempfile

# Hypothesis caches go to a temp dir, not into the cwd (the repo root).
os.environ.setdefault("HYPOTHESIS_STORAGE_DIRECTORY",
                      os.path.join(tempfile.gettempdir(), "quartercar_recording_hypothesis"))

from hypothesis import settings

# No example database: keep test runs from writing .hypothesis/ into the cwd.
settings.register_profile("quartercar_recording", database=None)
settings.load_profile("quartercar_recording")
