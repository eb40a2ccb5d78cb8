"""Scene files: what they read to, and one clear line for every malformed one."""

from __future__ import annotations

import json
import math

import pytest

from motiongraph.core.errors import FormatError
from motiongraph.scene.bundled import DEFAULT, load_scene, scene_path
from motiongraph.scene.room import Box, Circle, Room, RoomError, Wall
from motiongraph.scene.roomfile import MAX_SCENE_BYTES, load_room, parse_room, save_room
from tests.paths import DATA, ROOT

SCENES = DATA / "scenes"


def _write(tmp_path, text: str | bytes, name: str = "scene.json"):
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


def test_the_corridor_reads_as_two_walls_with_a_doorway_between_them():
    room = load_room(SCENES / "corridor.json")
    assert room.bounds == (-4.0, -3.0, 4.0, 3.0)
    assert room.obstacles == (Wall((-4.0, 0.0), (0.5, 0.0), 0.2), Wall((1.7, 0.0), (4.0, 0.0), 0.2))
    assert room.name == "corridor with one doorway"


def test_each_kind_takes_its_options_and_defaults():
    room = parse_room({"bounds": [0, 0, 10, 10], "obstacles": [
        {"wall": [1, 1, 4, 1]},
        {"box": [5, 5, 2, 1], "yaw": 90, "height": 0.5},
        {"circle": [8, 8, 0.5]}]})
    wall, box, circle = room.obstacles
    assert wall.thickness == 0.2 and wall.height == 2.5
    assert box == Box((5.0, 5.0), 2.0, 1.0, 90.0, 0.5)
    assert circle == Circle((8.0, 8.0), 0.5) and circle.height == 2.5


def test_a_box_yaw_is_degrees_with_the_heading_convention():
    # yaw 90 turns the depth axis (+z) onto +x, as heading 90 faces +x
    box = Box((0.0, 0.0), 2.0, 1.0, yaw_deg=90.0)
    (ux, uz), (vx, vz) = box.axes()
    assert (round(ux, 12), round(uz, 12)) == (0.0, -1.0)
    assert (round(vx, 12), round(vz, 12)) == (1.0, 0.0)
    xs, zs = zip(*box.corners(), strict=True)
    assert (min(xs), max(xs), min(zs), max(zs)) == pytest.approx((-0.5, 0.5, -1.0, 1.0))


def test_corners_run_counter_clockwise_in_x_z():
    for ob in (Box((1.0, 2.0), 2.0, 1.0, 30.0), Wall((0.0, 0.0), (3.0, 1.0), 0.4)):
        c = ob.corners()
        area = sum(c[i][0] * c[(i + 1) % 4][1] - c[(i + 1) % 4][0] * c[i][1]
                   for i in range(4)) / 2
        assert area > 0


def test_a_saved_room_reads_back_equal(tmp_path):
    room = load_room(ROOT / "assets" / "scenes" / "room.json")
    save_room(tmp_path / "copy.json", room)
    assert load_room(tmp_path / "copy.json") == room


def test_default_names_the_bundled_room():
    assert scene_path(DEFAULT) == ROOT / "assets" / "scenes" / "room.json"
    assert scene_path("mine.json").name == "mine.json"
    assert load_scene(DEFAULT).name.startswith("default room")


def test_the_bundled_room_is_found_through_the_assets_variable(tmp_path, monkeypatch):
    (tmp_path / "scenes").mkdir()
    (tmp_path / "scenes" / "room.json").write_text('{"bounds": [0, 0, 3, 3], "name": "mine"}')
    monkeypatch.setenv("MOTIONGRAPH_ASSETS", str(tmp_path))
    assert load_scene(DEFAULT).name == "mine"


@pytest.mark.parametrize(("text", "message"), [
    ("{\"bounds\": [0, 0, 5, 5],", "scene.json:1: expected JSON"),
    ("", "expected JSON (expecting value at column 1), found the end of the file"),
    ("[1, 2]", "expected a JSON object with 'bounds' and 'obstacles', found a list of 2"),
    ('{"obstacles": []}', "expected 'bounds': [xmin, zmin, xmax, zmax], found no bounds"),
    ('{"bounds": [5, 0, 0, 5]}', "expected bounds [xmin, zmin, xmax, zmax] with xmin < xmax"),
    ('{"bounds": [0, 5, 5, 5]}', "with xmin < xmax and zmin < zmax, found [0, 5, 5, 5]"),
    ('{"bounds": [0, 0, 5]}', "expected bounds [xmin, zmin, xmax, zmax]: 4 numbers, found 3"),
    ('{"bounds": [0, 0, 500, 5]}', "expected bounds at most 100 m a side, found 500 m"),
    ('{"bounds": [0, 0, NaN, 5]}', "expected finite numbers, found NaN"),
    ('{"bounds": [0, 0, Infinity, 5]}', "expected finite numbers, found Infinity"),
    ('{"bounds": [0, 0, 1e999, 5]}', "expected bounds xmax a finite number, found inf"),
    ('{"bounds": [0, 0, true, 5]}', "expected bounds xmax a number, found true"),
    ('{"bounds": [0, 0, 5, 5], "walls": []}', "only the keys 'bounds', 'obstacles' and 'name'"),
    ('{"bounds": [0, 0, 5, 5], "obstacles": [{"sofa": [1, 1, 1, 1]}]}',
     "expected obstacles[0] one of the kinds 'wall', 'box', 'circle', found the kind 'sofa'"),
    ('{"bounds": [0, 0, 5, 5], "obstacles": [{"box": [1, 1, 1, 1], "circle": [1, 1, 1]}]}',
     "found 2 kinds (box, circle)"),
    ('{"bounds": [0, 0, 5, 5], "obstacles": [{"box": [1, 1, -1, 1]}]}',
     "expected obstacles[0] (box) a positive width_x, found -1"),
    ('{"bounds": [0, 0, 5, 5], "obstacles": [{"box": [1, 1, 1, 0]}]}',
     "expected obstacles[0] (box) a positive depth_z, found 0"),
    ('{"bounds": [0, 0, 5, 5], "obstacles": [{"circle": [1, 1, -0.5]}]}',
     "expected obstacles[0] (circle) a positive radius, found -0.5"),
    ('{"bounds": [0, 0, 5, 5], "obstacles": [{"wall": [1, 1, 3, 1], "thickness": 0}]}',
     "expected obstacles[0] (wall) a positive thickness, found 0"),
    ('{"bounds": [0, 0, 5, 5], "obstacles": [{"wall": [1, 1, 1, 1]}]}',
     "expected obstacles[0] (wall) a wall at least 1 mm long, found 0 m"),
    ('{"bounds": [0, 0, 5, 5], "obstacles": [{"box": [1, 1, 1, 1], "yaw": "east"}]}',
     "expected obstacles[0] yaw a number, found the string 'east'"),
    ('{"bounds": [0, 0, 5, 5], "obstacles": [{"box": [1, 1, 1, 1], "thickness": 2}]}',
     "expected obstacles[0] (box) options 'yaw', 'height' only, found 'thickness'"),
    ('{"bounds": [0, 0, 5, 5], "obstacles": [{"circle": [4.8, 1, 0.5]}]}',
     "expected obstacle 0 inside the bounds, found it reaches 0.3 m outside them"),
    ('{"bounds": [0, 0, 5, 5], "obstacles": [{"wall": [-9, 1, -8, 1]}]}',
     "expected obstacle 0 inside the bounds"),
    ('{"bounds": [0, 0, 5, 5], "obstacles": {"box": [1, 1, 1, 1]}}',
     "expected 'obstacles' a list, found an object"),
    ('{"bounds": [0, 0, 5, 5], "obstacles": [7]}',
     "expected obstacles[0] an object such as {\"box\": [...]}, found the number 7"),
])
def test_a_malformed_scene_is_one_line_naming_the_file(tmp_path, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(FormatError) as info:
        load_room(path)
    line = str(info.value)
    assert "\n" not in line
    assert line.startswith(str(path))
    assert message in line


def test_a_scene_nested_too_deep_is_refused_not_a_crash(tmp_path):
    path = _write(tmp_path, "[" * 100_000 + "]" * 100_000)
    with pytest.raises(FormatError, match="nesting too deep to read"):
        load_room(path)


def test_a_huge_scene_file_is_refused_before_it_is_read(tmp_path):
    path = _write(tmp_path, b" " * (MAX_SCENE_BYTES + 1))
    with pytest.raises(FormatError, match=rf"at most {MAX_SCENE_BYTES} bytes, found "
                                          rf"{MAX_SCENE_BYTES + 1} bytes"):
        load_room(path)


def test_an_integer_beyond_any_float_is_refused(tmp_path):
    path = _write(tmp_path, '{"bounds": [0, 0, 1' + "0" * 400 + ', 5]}')
    with pytest.raises(FormatError, match="xmax a finite number"):
        load_room(path)


def test_missing_folder_and_binary_files_are_one_line(tmp_path):
    with pytest.raises(FormatError, match="expected a scene file, found no such file"):
        load_room(tmp_path / "none.json")
    with pytest.raises(FormatError, match="expected a scene file, found a folder"):
        load_room(tmp_path)
    with pytest.raises(FormatError, match="expected UTF-8 text, found byte 0"):
        load_room(_write(tmp_path, b"\xff\xfe{}"))


def test_rooms_built_in_code_obey_the_same_rules():
    with pytest.raises(RoomError, match="a positive radius, found 0"):
        Circle((0.0, 0.0), 0.0)
    with pytest.raises(RoomError, match="a finite cx"):
        Box((math.nan, 0.0), 1.0, 1.0)
    with pytest.raises(RoomError, match="inside the bounds"):
        Room((0.0, 0.0, 1.0, 1.0), (Circle((0.9, 0.5), 0.2),))


def test_the_test_scenes_are_valid(tmp_path):
    for path in sorted(SCENES.glob("*.json")):
        assert isinstance(load_room(path), Room), path
        json.loads(path.read_text())
