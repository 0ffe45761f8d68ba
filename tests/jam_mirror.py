"""The skip marker of the tests that read OpenSim-JAM's released files from the mirror of github
clnsmith/opensim-jam at its pinned commit (knee_drake.data.jam_release; CI has no mirror, and the
files are not committed)."""

import pytest

from knee_drake.data import jam_release

needs_mirror = pytest.mark.skipif(jam_release.mirror() is None,
                                  reason="no mirror of github clnsmith/opensim-jam at fb77705 "
                                         "($KNEE_DRAKE_JAM_MIRROR): JAM's released files are not committed")
