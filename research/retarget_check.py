"""Content on other bodies, as a user meets it: the 100STYLE clip, Xia clips scaled per segment and Xia walks,
each restyled with one reference by ``jaxstyle stylize``'s path (``transfer.stylize``, then the IK of
``transfer.restyled_bvh``), with measures that share nothing with training:

- skate: mean horizontal speed of a foot joint while the content's foot is planted, % of the height per second
  (what ``jaxstyle stylize`` prints), for the content, the raw prediction and the written BVH;
- IK: how far the written BVH lands from the prediction, mean and worst frame, % of the height;
- change: mean per-joint distance from content to result, both with each frame's root at the origin, in body
  heights (``retarget.skeleton_height`` of the content);
- domain: the largest ``transfer.domain_distances`` of the content (training SDs).

``python research/retarget_check.py [--ckpt bundled] [--style ../shared/data/xia/old_01_000.bvh]``.
RESULTS.md: Content on other skeletons.
"""

from __future__ import annotations

import argparse
import pathlib
import tempfile
import warnings

import numpy as np

from common import BUNDLED, load_ckpt
from jaxstyle import bvh, contacts, retarget, transfer
from jaxstyle.data import xia

DATA = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data"
SCALES = ((1.3, 0.75), (0.8, 1.25))  # (legs, arms)


def scaled_segments(motion: bvh.Motion, legs: float, arms: float) -> bvh.Motion:
    return bvh.scale_bones(motion, {"LeftUpLeg": legs, "RightUpLeg": legs, "LeftForeArm": arms,
                                    "RightForeArm": arms}, root_path=legs)


def measure(run, content: transfer.Clip, style: transfer.Clip) -> dict[str, float]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        positions, _ = transfer.stylize(run, content, style)
    restyled = transfer.restyled_bvh(content, positions)
    reached = retarget.place_points(*bvh.world_transforms(restyled.motion), content.joints, content.points)
    h = restyled.height
    skate = [100 * contacts.skate(p, restyled.contact, content.fps) / h for p in (content.positions, positions,
                                                                                 reached)]
    ik = np.linalg.norm(reached - positions, axis=-1) / h
    def rooted(p):
        return p - p[:, :1]
    change = np.linalg.norm(rooted(positions) - rooted(content.positions), axis=-1).mean() / h
    out = {"skate content": skate[0], "skate prediction": skate[1], "skate written": skate[2],
           "IK mean %": 100 * ik.mean(), "IK worst frame %": 100 * ik.max(axis=1).max(), "change": change}
    frame = transfer.model_frame(run, content, transfer.training_body(run))
    out["domain SD"] = float(transfer.domain_distances(run, frame.to_model(content.positions)).max())
    out["_positions"] = positions
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ckpt", default=BUNDLED)
    p.add_argument("--style", default=str(DATA / "xia" / "old_01_000.bvh"))
    p.add_argument("--walks", type=int, default=8, help="Xia walks of the other styles to measure")
    args = p.parse_args()
    run = load_ckpt(args.ckpt, ("stylizer",))
    style = transfer.load_clip(args.style)
    rows = {}
    for path in sorted((DATA / "100style").glob("*.bvh")):
        rows[f"100style/{path.name}"] = measure(run, transfer.load_clip(path), style)
    reference_style = xia.parse_name(pathlib.Path(args.style).name)[0]
    walks = [f for f in sorted((DATA / "xia").glob("*.bvh"))
             if xia.parse_name(f.name)[1] == "walk" and xia.parse_name(f.name)[0] != reference_style]
    for path in walks[:args.walks]:
        rows[f"xia/{path.name}"] = measure(run, transfer.load_clip(path), style)
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("neutral_01_000.bvh", "neutral_18_000.bvh", "angry_13_000.bvh"):
            plain = rows.get(f"xia/{name}") or measure(run, transfer.load_clip(DATA / "xia" / name), style)
            for legs, arms in SCALES:
                path = pathlib.Path(tmp) / f"legs{legs}_arms{arms}_{name}"
                bvh.write(path, scaled_segments(bvh.read(DATA / "xia" / name), legs, arms))
                clip = transfer.load_clip(path)
                row = measure(run, clip, style)
                plain_clip = transfer.load_clip(DATA / "xia" / name)
                back = retarget.repose(row["_positions"], clip.body, plain_clip.body)
                h = retarget.skeleton_height(plain_clip.positions)
                row["vs unscaled"] = float(np.linalg.norm(back - plain["_positions"], axis=-1).max() / h)
                rows[f"scaled/{path.name}"] = row
    keys = ["skate content", "skate prediction", "skate written", "IK mean %", "IK worst frame %", "change",
            "domain SD", "vs unscaled"]
    print("| clip | " + " | ".join(keys) + " |")
    print("|---" * (len(keys) + 1) + "|")
    for name, row in rows.items():
        cells = [f"{row[k]:.3f}" if k in row else "" for k in keys]
        print(f"| {name} | " + " | ".join(cells) + " |")
    walk_change = np.mean([r["change"] for n, r in rows.items() if n.startswith("xia/")])
    print(f"mean change of the Xia walks: {walk_change:.4f} body heights")


if __name__ == "__main__":
    main()
