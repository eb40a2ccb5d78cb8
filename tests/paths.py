"""Where the tests find the repository's files (built from this file, not the working folder)."""

from pathlib import Path

#: The repository.
ROOT = Path(__file__).resolve().parent.parent
#: Small test fixtures.
DATA = ROOT / "tests" / "data"
#: Bundled mocap.
MOCAP = ROOT / "assets" / "mocap"
