"""Mission files for ``sitl-gcs mission upload``: YAML in local NED and QGC WPL 110 become the
MISSION_ITEM_INT fields the autopilot's mission protocol reads; every bad file is refused with
its name and the item."""

from __future__ import annotations

import math

import pytest
from pymavlink import mavwp
from pymavlink.dialects.v20 import common as mavlink2

from gcs_tools.mission_file import LOCAL_SCALE, UNSET, MissionFileError, load

YAML = """
- takeoff: 5
- speed: 3
- waypoint: [10, -2.5, -5]
- waypoint: {ned: [10, 10, -6], hold_s: 2, radius_m: 0.5}
- loiter: 3
- rtl
"""


def test_yaml_items_in_local_ned(tmp_path):
    f = tmp_path / "m.yaml"
    f.write_text(YAML)
    items = load(f)
    assert [i.command for i in items] == [
        mavlink2.MAV_CMD_NAV_TAKEOFF,
        mavlink2.MAV_CMD_DO_CHANGE_SPEED,
        mavlink2.MAV_CMD_NAV_WAYPOINT,
        mavlink2.MAV_CMD_NAV_WAYPOINT,
        mavlink2.MAV_CMD_NAV_LOITER_TIME,
        mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    ]
    take, speed, wp, wp2, loiter, _ = items
    # take-off where it is, to 5 m above home
    assert (take.frame, take.x, take.y, take.z) == (mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, UNSET, UNSET, 5.0)
    assert speed.params[:2] == (1.0, 3.0)
    assert wp.frame == mavlink2.MAV_FRAME_LOCAL_NED
    assert (wp.x / LOCAL_SCALE, wp.y / LOCAL_SCALE, wp.z) == (10.0, -2.5, -5.0)
    assert wp2.params[:2] == (2.0, 0.5) and math.isnan(wp2.params[3])
    assert loiter.params[0] == 3.0 and (loiter.x, loiter.y) == (UNSET, UNSET) and math.isnan(loiter.z)


def test_qgc_wpl_file_passes_frames_through_and_drops_the_home_row(tmp_path):
    wp = mavwp.MAVWPLoader()
    mav = mavlink2.MAVLink(None)
    rel = mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT
    for seq, (cmd, frame, lat, lon, alt, current) in enumerate(
        [
            (mavlink2.MAV_CMD_NAV_WAYPOINT, mavlink2.MAV_FRAME_GLOBAL, 47.3977, 8.5456, 488.0, 1),  # home
            (mavlink2.MAV_CMD_NAV_TAKEOFF, rel, 0.0, 0.0, 5.0, 0),
            (mavlink2.MAV_CMD_NAV_WAYPOINT, rel, 47.3978, 8.5457, 5.0, 0),
        ]
    ):
        wp.add(mav.mission_item_encode(1, 1, seq, frame, cmd, current, 1, 0, 0, 0, 0, lat, lon, alt))
    f = tmp_path / "m.waypoints"
    wp.save(str(f))
    assert f.read_text().startswith("QGC WPL 110")
    items = load(f)
    assert [i.command for i in items] == [mavlink2.MAV_CMD_NAV_TAKEOFF, mavlink2.MAV_CMD_NAV_WAYPOINT]
    assert items[1].frame == rel and items[1].x == round(47.3978 * 1e7) and items[1].z == 5.0


@pytest.mark.parametrize(
    "text, says",
    [
        ("- waypoint: [1, 2]\n", "item 0: a point is [north, east, down]"),
        ("- takeoff: 5\n- waypoint: [1, 2, .nan]\n", "item 1: north/east/down must be finite"),
        ("- hover: 3\n", "item 0: unknown item 'hover'"),
        ("- waypoint: {ned: [1, 2, -3], hold: 2}\n", "item 0: waypoint: unknown keys ['hold']"),
        ("- loiter: soon\n", "item 0: loiter time [s] must be a number"),
        ("takeoff: 5\n", "a mission is a non-empty list of items"),
        ("[]\n", "a mission is a non-empty list of items"),
        ("- [unclosed\n", "not YAML"),
    ],
)
def test_bad_files_name_the_file_and_the_item(tmp_path, text, says):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(MissionFileError) as e:
        load(f)
    assert str(e.value).startswith(f"{f}: ") and says in str(e.value), str(e.value)


def test_missing_file(tmp_path):
    with pytest.raises(MissionFileError, match="nope.yaml: No such file"):
        load(tmp_path / "nope.yaml")


def test_the_readme_example_loads():
    from pathlib import Path

    items = load(Path(__file__).resolve().parents[2] / "docs/examples/square_mission.yaml")
    assert (
        items[0].command == mavlink2.MAV_CMD_NAV_TAKEOFF and items[-1].command == mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH
    )
