"""tools/vendor_newton_xpbd.py: the vendored XPBD solves are Newton's but for the edits the script lists."""

import sys
from pathlib import Path

import newton
import pytest

from wmppi.kernels import xpbd_lean, xpbd_listed_mimics

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
import vendor_newton_xpbd  # noqa: E402


@pytest.mark.skipif(newton.__version__ != xpbd_lean.NEWTON_VERSION,
                    reason=f"the vendored solves were written from Newton {xpbd_lean.NEWTON_VERSION}")
def test_the_vendored_solves_are_newtons_but_for_the_listed_edits():
    assert xpbd_listed_mimics.NEWTON_VERSION == xpbd_lean.NEWTON_VERSION
    assert vendor_newton_xpbd.check() == ""


def test_a_changed_file_is_reported(tmp_path, monkeypatch):
    stale = tmp_path / "xpbd_lean.py"
    stale.write_text(vendor_newton_xpbd.LEAN_TARGET.read_text().replace("wp.static(False)", "False", 1))
    monkeypatch.setattr(vendor_newton_xpbd, "LEAN_TARGET", stale)
    assert "wp.static(False)" in vendor_newton_xpbd.check()


def test_the_vendoring_stops_where_newton_changed():
    spec = vendor_newton_xpbd.LEAN_JOINTS
    broken = (*spec[:3], [("    if type == JointType.DISTANCE:\n", "    if wp.static(False):\n", 2)])  # once in Newton
    with pytest.raises(SystemExit, match="occurs 1 times, expected 2"):
        vendor_newton_xpbd.vendored(broken, forbidden=())
