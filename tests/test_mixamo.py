"""Mixamo's joint names are built in, bare or with the ``mixamorig:`` / ``mixamorig1:`` prefixes."""

import dataclasses

import numpy as np
import pytest

from conftest import data_dir
from jaxstyle import bvh, retarget, skeleton, transfer

# Mixamo's rig as its exports name it (fingers, head and toe ends included).
_SIDES = ["Shoulder", "Arm", "ForeArm", "Hand"] + [f"Hand{finger}{i}" for finger in
                                                   ("Thumb", "Index", "Middle", "Ring", "Pinky") for i in range(1, 5)]
MIXAMO_RIG = (["Hips", "Spine", "Spine1", "Spine2", "Neck", "Head", "HeadTop_End"]
              + [side + name for side in ("Left", "Right") for name in _SIDES]
              + [side + name for side in ("Left", "Right") for name in ("UpLeg", "Leg", "Foot", "ToeBase", "Toe_End")])
# A CMU clip renamed into Mixamo's names: Mixamo's Spine1 and Spine2 are CMU's Spine and Spine1 (the chest the arms
# hang from), its Neck is CMU's Neck1. CMU's joints that Mixamo lacks keep names of their own.
CMU_TO_MIXAMO = {"LowerBack": "Spine", "Spine": "Spine1", "Spine1": "Spine2", "Neck": "NeckBase", "Neck1": "Neck",
                 "LHipJoint": "LeftHipJoint", "RHipJoint": "RightHipJoint", "LThumb": "LeftHandThumb1",
                 "RThumb": "RightHandThumb1"}
CENTIMETRES = 2.54 / 0.45  # CMU's units (1/0.45 inch) in centimetres, as Mixamo's exports are


@pytest.mark.parametrize("prefix", ["", "mixamorig:", "mixamorig1:"])
def test_mixamos_rig_maps_with_each_prefix(prefix):
    mapping = retarget.choose_map([prefix + n for n in MIXAMO_RIG])
    assert mapping["Spine1"] == prefix + "Spine2" and mapping["Neck1"] == prefix + "Neck"
    assert mapping["LeftHandIndex1"] == prefix + "LeftHandIndex1"


@pytest.mark.parametrize("prefix", ["", "mixamorig:", "mixamorig1:"])
def test_a_mixamo_named_clip_has_the_cmu_clips_model_joints(prefix, tmp_path):
    source = bvh.read(data_dir("cmu") / "02_01.bvh")
    names = [prefix + CMU_TO_MIXAMO.get(n, n) for n in source.names]
    values = source.values.copy()
    values[:, :3] *= CENTIMETRES  # the root's position channels
    mixamo = dataclasses.replace(source, names=names, offsets=source.offsets * CENTIMETRES,
                                 end_sites=[(j, o * CENTIMETRES) for j, o in source.end_sites], values=values)
    path = tmp_path / "mixamo.bvh"
    bvh.write(path, mixamo)
    clip = transfer.load_clip(path)
    np.testing.assert_allclose(clip.positions, retarget.model_positions(source) * CENTIMETRES, atol=1e-4)
    assert [clip.motion.names[j] for j in clip.joints][skeleton.model_index("Spine")] == prefix + "Spine1"


def test_a_cmu_skeleton_still_maps_as_cmu():
    names = bvh.read(data_dir("cmu") / "02_01.bvh").names
    assert retarget.choose_map(names) is retarget.CMU_MAP
