"""Rewrite a template's viewpoints with ``at_suite.geometry.look_at``: each waypoint of ACTION keeps its position
and viewing axis (the site's +z) and gets look_at's roll (x = z x up), so that both rolls of a view can be
checked with ``at-suite validate --reach`` and a servo run (docs/template-format.md, Authoring: "Joint-limit
margin").

    python examples/viewpoints/reroll.py benchmarks/heldout_templates/door_viewpoints.json inspect_handle out.json
    python examples/viewpoints/reroll.py IN ACTION OUT --up 0 0 -1     # the other roll
"""

from __future__ import annotations

import argparse

import numpy as np

from at_suite import geometry as geo
from at_suite.templates import dump, dumps, from_dict, load


def reroll(template, action: str, up=(0.0, 0.0, 1.0)) -> dict:
    """The template as a dict, ``action``'s waypoints given look_at's roll about their own viewing axes."""
    data = dump(load(template))
    for wp in data["actions"][action]["waypoints"]:
        origin = wp["origin"]
        quat = origin["quat"] if "quat" in origin else geo.rpy_to_quat(origin["rpy"])
        T = geo.make_pose(origin["xyz"], quat)
        eye = T[:3, 3]
        L = geo.look_at(eye, eye + T[:3, 2], up=up)
        wp["origin"] = {"xyz": [round(float(v), 6) for v in eye],
                        "quat": [round(float(v), 6) for v in geo.pose_quat(L)]}
    data["name"] = f"{data['name']}_rerolled"
    return data


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("template")
    parser.add_argument("action")
    parser.add_argument("out")
    parser.add_argument("--up", type=float, nargs=3, default=(0.0, 0.0, 1.0), help="look_at's up (default 0 0 1)")
    args = parser.parse_args()
    with open(args.out, "w", encoding="utf-8") as f:
        f.write(dumps(from_dict(reroll(args.template, args.action, np.array(args.up)))))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
