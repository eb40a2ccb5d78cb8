"""Round trips through the AMC/ASF and BVH writers, and an independent BVH reader (pybvh)."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest

from motiongraph.core import quat
from motiongraph.core.motion import Motion
from motiongraph.core.resample import resample
from motiongraph.core.skeleton import make_skeleton
from motiongraph.mocap import amc_writer, bvh_writer
from motiongraph.mocap.amc import read_amc
from motiongraph.mocap.amc_writer import write_amc
from motiongraph.mocap.asf import read_asf
from motiongraph.mocap.asf_writer import plan_asf, skeleton_to_asf_text, write_skeleton_asf
from motiongraph.mocap.bvh import read_bvh
from motiongraph.mocap.bvh_writer import bvh_text, write_bvh
from tests.paths import DATA, ROOT

DATA = DATA
CMU = ROOT / "assets" / "mocap" / "cmu16"
CM = 100.0


def by_name(m: Motion, names: list[str]) -> np.ndarray:
    """World positions (F, len(names), 3) of the named joints, metres."""
    return m.positions()[:, [m.skeleton.index(n) for n in names]]


def max_error_cm(a: Motion, b: Motion) -> float:
    """Largest distance between same-named joints of two clips, cm."""
    names = [n for n in a.skeleton.names if n in b.skeleton.names]
    return float(np.max(np.abs(by_name(a, names) - by_name(b, names)))) * CM


def same_skeleton(a, b, atol: float = 1e-9) -> bool:
    return (a.same_structure(b, atol=atol) and a.channels == b.channels
            and a.rot_orders == b.rot_orders and np.array_equal(a.end_sites, b.end_sites))


# -- AMC / ASF ----------------------------------------------------------------------------
def test_amc_to_amc_reproduces_the_numbers(tmp_path, amc_16_15, cmu_asf):
    write_amc(tmp_path / "out.amc", amc_16_15, tmp_path / "out.asf", source_asf=cmu_asf)
    again = read_amc(tmp_path / "out.amc", tmp_path / "out.asf")
    old, new = amc_16_15.raw.values, again.raw.values
    assert again.raw.layout == amc_16_15.raw.layout
    # CMU prints 6 significant digits: every number comes back exactly, except rounding
    # noise below 1e-9 (such as -1.16413e-14), which is written as 0
    big = np.abs(old) >= 1e-9
    np.testing.assert_array_equal(new[big], old[big])
    assert np.max(np.abs(new - old)) < 1e-9


def test_amc_writes_an_asf_with_the_same_skeleton_and_cmu_units(tmp_path, amc_16_15, cmu_asf):
    write_amc(tmp_path / "out.amc", amc_16_15, tmp_path / "out.asf", source_asf=cmu_asf)
    asf = read_asf(tmp_path / "out.asf")
    assert asf.length_scale == pytest.approx(0.45)
    assert same_skeleton(asf.skeleton, cmu_asf.skeleton)
    for name, bone in cmu_asf.bones.items():
        assert asf.bones[name].limits == bone.limits
        assert asf.bones[name].id == bone.id


def test_amc_without_its_source_keeps_the_units_the_raw_numbers_were_read_with(
        tmp_path, amc_16_15):
    write_amc(tmp_path / "out.amc", amc_16_15, tmp_path / "out.asf")
    assert read_asf(tmp_path / "out.asf").length_scale == pytest.approx(0.45)


def test_amc_alone_fits_the_source_asf(tmp_path, amc_16_15, cmu_asf):
    write_amc(tmp_path / "only.amc", amc_16_15)
    assert not (tmp_path / "only.asf").exists()
    again = read_amc(tmp_path / "only.amc", cmu_asf)
    assert max_error_cm(again, amc_16_15) < 1e-4


@pytest.mark.parametrize("name", ["16.asf", "slide.asf", "turn.asf"])
def test_asf_to_asf_gives_the_same_skeleton(tmp_path, name):
    src = read_asf((CMU if name == "16.asf" else DATA) / name)
    write_skeleton_asf(tmp_path / "copy.asf", src)
    copy = read_asf(tmp_path / "copy.asf")
    assert same_skeleton(copy.skeleton, src.skeleton)
    assert copy.length_unit_m == pytest.approx(src.length_unit_m, rel=1e-12)
    assert [b.dof for b in copy.bones.values()] == [b.dof for b in src.bones.values()]


def test_translation_and_length_dofs_round_trip_through_amc(tmp_path):
    asf = read_asf(DATA / "slide.asf")
    m = read_amc(DATA / "slide.amc", asf)
    write_amc(tmp_path / "s.amc", m, tmp_path / "s.asf", source_asf=asf)
    again = read_amc(tmp_path / "s.amc", tmp_path / "s.asf")
    np.testing.assert_array_equal(again.raw.values, m.raw.values)
    np.testing.assert_allclose(again.positions(), m.positions(), atol=1e-12)


def test_radian_amc_is_written_in_degrees(tmp_path):
    asf = read_asf(DATA / "turn.asf")
    text = (DATA / "turn.amc").read_text().replace(":DEGREES", ":RADIANS")
    (tmp_path / "rad.amc").write_text(text)
    m = read_amc(tmp_path / "rad.amc", asf)
    write_amc(tmp_path / "deg.amc", m, tmp_path / "deg.asf", source_asf=asf)
    again = read_amc(tmp_path / "deg.amc", tmp_path / "deg.asf")
    assert ":DEGREES" in (tmp_path / "deg.amc").read_text()
    np.testing.assert_allclose(again.raw.values[:, -1], np.rad2deg(np.arange(10.0)), atol=5e-7)
    np.testing.assert_allclose(again.positions(), m.positions(), atol=1e-8)


def test_resampled_amc_round_trips_through_amc(tmp_path, amc_16_15, cmu_asf):
    clip = resample(amc_16_15, 30)  # no raw numbers: angles are decomposed
    write_amc(tmp_path / "r.amc", clip, tmp_path / "r.asf", source_asf=cmu_asf)
    again = read_amc(tmp_path / "r.amc", tmp_path / "r.asf", fps=30)
    assert max_error_cm(again, clip) < 1e-3


# -- BVH ----------------------------------------------------------------------------------
def test_amc_to_bvh_reproduces_world_positions(tmp_path, amc_16_15):
    write_bvh(tmp_path / "a.bvh", amc_16_15)
    b = read_bvh(tmp_path / "a.bvh")
    assert b.skeleton.names == amc_16_15.skeleton.names
    assert b.fps == 120
    err = np.max(np.abs(b.positions() - amc_16_15.positions())) * CM
    assert err < 1e-3


def test_amc_root_angles_are_written_unchanged_to_bvh(tmp_path, amc_16_15):
    # the CMU root has no axis, so its 'rx ry rz' become 'Zrotation Yrotation Xrotation'
    write_bvh(tmp_path / "a.bvh", amc_16_15)
    b = read_bvh(tmp_path / "a.bvh")
    assert b.skeleton.channels[0] == ("tx", "ty", "tz", "rz", "ry", "rx")
    np.testing.assert_array_equal(b.raw.values[:, 3:6][:, ::-1], amc_16_15.raw.values[:, 3:6])


def test_bvh_to_bvh_reproduces_numbers_and_positions(tmp_path, bvh_16_15):
    write_bvh(tmp_path / "b.bvh", bvh_16_15)
    b = read_bvh(tmp_path / "b.bvh")
    assert b.skeleton.channels == bvh_16_15.skeleton.channels
    big = np.abs(bvh_16_15.raw.values) >= 1e-9
    np.testing.assert_array_equal(b.raw.values[big], bvh_16_15.raw.values[big])
    assert np.max(np.abs(b.positions() - bvh_16_15.positions())) * CM < 1e-3


def test_resampled_bvh_round_trips(tmp_path, bvh_16_15):
    clip = resample(bvh_16_15, 50)
    write_bvh(tmp_path / "r.bvh", clip)
    b = read_bvh(tmp_path / "r.bvh")
    assert b.fps == 50
    assert np.max(np.abs(b.positions() - clip.positions())) * CM < 1e-3


def test_bvh_to_amc_inserts_connector_bones_and_keeps_positions(tmp_path, bvh_16_15):
    plan = write_amc(tmp_path / "c.amc", bvh_16_15, tmp_path / "c.asf")
    links = {b.name: b for b in plan.bones if b.joint is None}
    # the femurs start away from the hips: each hangs from a dof-less link bone
    assert set(links) == {"lfemur_link", "rfemur_link"}
    asf = read_asf(tmp_path / "c.asf")
    assert asf.length_scale == 1.0  # one ASF unit is one inch
    assert asf.bones["lfemur_link"].dof == ()
    assert asf.children["root"] == ["lowerback", "rfemur_link", "lfemur_link"]
    again = read_amc(tmp_path / "c.amc", asf)
    assert max_error_cm(again, bvh_16_15) < 1e-3


def test_translation_channels_on_a_non_root_joint_are_written(tmp_path):
    m = read_bvh(DATA / "odd_channels.bvh")
    text = bvh_text(m)
    assert "CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation" in text
    write_bvh(tmp_path / "o.bvh", m)
    b = read_bvh(tmp_path / "o.bvh")
    np.testing.assert_allclose(b.positions(), m.positions(), atol=1e-9)
    write_amc(tmp_path / "o.amc", m, tmp_path / "o.asf")
    asf = read_asf(tmp_path / "o.asf")
    assert asf.bones["slider"].dof == ("tx", "ty", "tz", "rx", "ry", "rz")
    # positions are printed in inches to 6 decimals (2.5e-6 cm)
    assert max_error_cm(read_amc(tmp_path / "o.amc", asf, fps=30), m) < 1e-5


def test_asf_length_dof_becomes_bvh_position_channels(tmp_path):
    m = read_amc(DATA / "slide.amc", DATA / "slide.asf")
    write_bvh(tmp_path / "s.bvh", m)
    b = read_bvh(tmp_path / "s.bvh")
    # the stretched tip moves, so it is a joint with channels ending in a zero End Site
    assert b.skeleton.channels[b.skeleton.index("lower_end")][:3] == ("tx", "ty", "tz")
    assert max_error_cm(b, m) < 1e-6


def test_channel_order_option_lists_the_given_axes(tmp_path, bvh_16_15):
    write_bvh(tmp_path / "x.bvh", bvh_16_15, channel_order="xyz")
    text = (tmp_path / "x.bvh").read_text()
    assert "CHANNELS 3 Xrotation Yrotation Zrotation" in text
    assert max_error_cm(read_bvh(tmp_path / "x.bvh"), bvh_16_15) < 1e-3


def test_metre_units_scale_the_numbers(tmp_path, bvh_16_15):
    write_bvh(tmp_path / "m.bvh", bvh_16_15, unit_m=1.0)
    b = read_bvh(tmp_path / "m.bvh", unit_m=1.0)
    assert max_error_cm(b, bvh_16_15) < 1e-3
    assert "OFFSET 6.939 97.422 -151.953" not in (tmp_path / "m.bvh").read_text()


# -- pybvh, an independent reader ---------------------------------------------------------
@pytest.mark.parametrize("source", ["amc", "bvh", "resampled"])
def test_pybvh_reads_our_bvh_with_the_same_positions(tmp_path, amc_16_15, bvh_16_15, source):
    pybvh = pytest.importorskip("pybvh")
    clip = {"amc": amc_16_15, "bvh": bvh_16_15, "resampled": resample(amc_16_15, 30)}[source]
    write_bvh(tmp_path / "p.bvh", clip)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = pybvh.read_bvh_file(tmp_path / "p.bvh", world_up="+y")
    joints = [n.name for n in theirs.nodes if not n.is_end_site()]
    assert joints == [n for n, e in zip(clip.skeleton.names, clip.skeleton.end_sites,
                                        strict=True) if not e]
    # pybvh's nodes are in file order, which is ours (end sites after their joint)
    np.testing.assert_allclose(theirs.node_positions(), clip.positions() * CM, atol=1e-3)
    assert theirs.fps == pytest.approx(clip.fps)


# -- the mapping ----------------------------------------------------------------------------
def test_leaf_joint_without_end_site_gets_a_short_bone(tmp_path):
    sk = make_skeleton(["root", "a", "b"], [-1, 0, 1],
                       np.array([[0, 0, 0], [0, 0, 0], [0, 0.3, 0]]))
    text = skeleton_to_asf_text(sk)
    (tmp_path / "s.asf").write_text(text)
    asf = read_asf(tmp_path / "s.asf")
    assert asf.skeleton.names == ("root", "a", "b", "b_end")
    np.testing.assert_allclose(asf.skeleton.offsets[:3], sk.offsets, atol=1e-7)
    np.testing.assert_allclose(asf.skeleton.offsets[3], [0, 0.01, 0], atol=1e-7)


def test_children_with_different_offsets_get_connectors():
    sk = make_skeleton(["root", "chest", "neck", "arm", "arm2", "chest_end"],
                       [-1, 0, 1, 1, 1, 1],
                       np.array([[0, 1, 0], [0, 0, 0], [0, 0.5, 0], [0.2, 0.4, 0],
                                 [0.2, 0.4, 0], [0, 0.5, 0.1]]),
                       end_sites=[False, False, False, False, False, True])
    plan = plan_asf(sk, 1.0)
    chest = next(b for b in plan.bones if b.name == "chest")
    # the two arms share an offset, so they are the main group; neck and the end site link
    np.testing.assert_allclose(chest.vector, [0.2, 0.4, 0])
    links = {b.name: b for b in plan.bones if b.joint is None}
    np.testing.assert_allclose(links["neck_link"].vector, [-0.2, 0.1, 0])
    np.testing.assert_allclose(links["chest_end_link"].vector, [-0.2, 0.1, 0.1])


def test_bvh_skeleton_gets_rx_ry_rz_dofs():
    m = read_bvh(DATA / "odd_channels.bvh")
    plan = plan_asf(m.skeleton, 0.0254, motion=m)
    assert plan.root_dof == ("tx", "ty", "tz", "rx", "ry", "rz")
    assert plan.root_rot_order == "xyz"


# -- failures -------------------------------------------------------------------------------
def test_a_failed_write_leaves_no_file(tmp_path, amc_16_15):
    rot = amc_16_15.rotations.copy()
    rot[5, 3] = np.nan
    bad = replace(amc_16_15, rotations=rot, raw=None)
    with pytest.raises(ValueError, match="non-finite"):
        write_bvh(tmp_path / "x.bvh", bad)
    with pytest.raises(ValueError, match="non-finite"):
        write_amc(tmp_path / "x.amc", bad, tmp_path / "x.asf")
    assert list(tmp_path.iterdir()) == []


def test_edited_rotations_are_not_written_from_stale_raw_numbers(tmp_path, bvh_16_15):
    rot = bvh_16_15.rotations.copy()
    turn = quat.from_yaw(np.deg2rad(30.0))
    rot[:, 0] = quat.mul(turn, rot[:, 0])
    edited = replace(bvh_16_15, rotations=rot)  # raw still holds the old numbers
    write_bvh(tmp_path / "e.bvh", edited)
    assert max_error_cm(read_bvh(tmp_path / "e.bvh"), edited) < 1e-3


def test_the_deepest_skeleton_the_reader_accepts_is_written_and_read_back(tmp_path):
    levels = 499  # one under the readers' depth limit
    names = [f"j{i}" for i in range(levels)]
    offsets = np.tile([0.0, 0.01, 0.0], (levels, 1))
    sk = make_skeleton(names, list(range(-1, levels - 1)), offsets)
    rotations = quat.identity((2, levels))
    motion = Motion(sk, np.zeros((2, 3)), rotations, 30.0)
    path = tmp_path / "deep.bvh"
    write_bvh(path, motion)
    back = read_bvh(path)
    assert back.skeleton.num_joints == levels
    np.testing.assert_allclose(back.positions(), motion.positions(), atol=1e-6)


@pytest.mark.parametrize("old_pair", [False, True], ids=["no files", "an old pair"])
def test_a_failure_between_the_asf_and_the_amc_leaves_neither_new_file(
    tmp_path, amc_16_15, cmu_asf, monkeypatch, old_pair
):
    asf, amc = tmp_path / "x.asf", tmp_path / "x.amc"
    if old_pair:
        asf.write_text("old skeleton")
        amc.write_text("old motion")

    def fail(*args, **kwargs):
        raise RuntimeError("killed between the ASF and the AMC")

    # the ASF is written (to its temporary file) before the AMC's frames
    monkeypatch.setattr(amc_writer, "write_amc_text", fail)
    with pytest.raises(RuntimeError, match="between the ASF and the AMC"):
        write_amc(amc, amc_16_15, asf, source_asf=cmu_asf)
    if old_pair:
        assert (asf.read_text(), amc.read_text()) == ("old skeleton", "old motion")
    assert sorted(p.name for p in tmp_path.iterdir()) == (["x.amc", "x.asf"] if old_pair
                                                           else [])


def test_streamed_text_does_not_depend_on_the_chunk_size(tmp_path, amc_16_15, cmu_asf,
                                                          monkeypatch):
    write_bvh(tmp_path / "whole.bvh", amc_16_15)
    write_amc(tmp_path / "whole.amc", amc_16_15, tmp_path / "whole.asf", source_asf=cmu_asf)
    # 471 frames in chunks of 7: 67 full chunks and a last one of 2 frames
    monkeypatch.setattr(bvh_writer, "CHUNK_FRAMES", 7)
    monkeypatch.setattr(amc_writer, "CHUNK_FRAMES", 7)
    write_bvh(tmp_path / "chunks.bvh", amc_16_15)
    write_amc(tmp_path / "chunks.amc", amc_16_15, tmp_path / "whole.asf", source_asf=cmu_asf)
    assert (tmp_path / "chunks.bvh").read_bytes() == (tmp_path / "whole.bvh").read_bytes()
    assert (tmp_path / "chunks.amc").read_bytes() == (tmp_path / "whole.amc").read_bytes()
    back = read_amc(tmp_path / "chunks.amc", read_asf(tmp_path / "whole.asf"))
    assert back.num_frames == 471
    assert max_error_cm(back, amc_16_15) < 1e-3
