"""QGroundControl .plan files for ``sitl-gcs mission upload`` (gcs_tools.mission_file.load_plan):
the mission's SimpleItems, the geofence's polygons and circles, the rally points, each as the
MISSION_ITEM_INT fields of its mission type; and the refusals naming the part and the item."""

import json
import math
import os

os.environ.setdefault("MAVLINK20", "1")  # before pymavlink's mavutil is imported (mavwp, in other test files)
import pytest  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from gcs_tools import mission_file  # noqa: E402

pytestmark = pytest.mark.unit
LAT, LON = 47.397742, 8.545594


def plan_doc(lat=LAT, lon=LON):
    """A plan as QGroundControl writes one (written here): take-off, two waypoints, RTL; a square
    inclusion fence, an exclusion circle; two rally points."""
    d = 1e-4
    simple = lambda cmd, frame, p: {"type": "SimpleItem", "command": cmd, "frame": frame, "params": p,  # noqa: E731
                                    "autoContinue": True}  # fmt: skip
    return {
        "fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
        "mission": {"version": 2, "items": [
            simple(22, 3, [0, 0, 0, None, lat, lon, 5]),
            simple(16, 3, [0, 0, 0, None, lat + d, lon, 5]),
            simple(16, 3, [0, 0, 0, None, lat + d, lon + d, 5]),
            simple(20, 2, [0, 0, 0, 0, 0, 0, 0]),
        ]},
        "geoFence": {"version": 2, "polygons": [{"inclusion": True, "version": 1, "polygon": [
            [lat - 3 * d, lon - 3 * d], [lat + 3 * d, lon - 3 * d], [lat + 3 * d, lon + 3 * d],
            [lat - 3 * d, lon + 3 * d]]}],
            "circles": [{"inclusion": False, "version": 1, "circle": {"center": [lat - d, lon - d], "radius": 4.0}}]},
        "rallyPoints": {"version": 2, "points": [[lat + d, lon + 2 * d, 0], [lat - 2 * d, lon, 10]]},
    }  # fmt: skip


def write_plan(path, doc=None):
    path.write_text(json.dumps(plan_doc() if doc is None else doc, indent=4))
    return path


def test_all_three_parts(tmp_path):
    plan = mission_file.load_plan(write_plan(tmp_path / "a.plan"))
    assert mission_file.is_plan(tmp_path / "a.plan")
    assert [it.command for it in plan.mission] == [22, 16, 16, 20]
    first = plan.mission[0]
    assert first.frame == mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT and (first.x, first.y) == (473977420, 85455940)
    assert math.isnan(first.params[3]) and first.z == 5
    assert plan.mission[3].frame == mavlink2.MAV_FRAME_MISSION and (plan.mission[3].x, plan.mission[3].y) == (0, 0)
    assert [it.command for it in plan.fence] == [5001] * 4 + [5004]
    assert all(it.params[0] == 4.0 for it in plan.fence[:4]) and plan.fence[4].params[0] == 4.0
    assert [it.command for it in plan.rally] == [5100, 5100] and plan.rally[1].z == 10


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda d: d["mission"]["items"].append({"type": "ComplexItem"}), "mission: item 4: ComplexItem unsupported"),
        (lambda d: d["mission"]["items"][1]["params"].pop(), "item 1: params must be a list of 7"),
        (lambda d: d["mission"]["items"][1]["params"].__setitem__(4, 95.0), "out of range"),
        (
            lambda d: d["geoFence"]["polygons"][0].__setitem__("polygon", [[LAT, LON]] * 2),
            "polygon 0: needs at least 3",
        ),
        (lambda d: d["geoFence"]["circles"][0]["circle"].__setitem__("radius", "big"), "radius must be a number"),
        (lambda d: d["rallyPoints"]["points"].append(["x", 1]), "latitude must be a number"),
        (lambda d: d.__setitem__("fileType", "Mission"), "not a QGroundControl plan"),
    ],
)
def test_refusals_name_the_part(tmp_path, edit, words):
    doc = plan_doc()
    edit(doc)
    with pytest.raises(mission_file.MissionFileError) as exc:
        mission_file.load_plan(write_plan(tmp_path / "b.plan", doc))
    assert words in str(exc.value)
    (tmp_path / "c.plan").write_text("{ not json")
    with pytest.raises(mission_file.MissionFileError, match="not a JSON plan"):
        mission_file.load_plan(tmp_path / "c.plan")
