"""Several robots on the page: who they are, the path drawn for each, what each does.

The page lists the hub's robots with their model and cmd_vel key (the deployment's
`devices.robots`, or its simulator's robots), shows each robot's box and state while the
fleet step runs, and saves a path per robot under follow/paths/ for that step.
"""

from __future__ import annotations

from camservo.fleet.run import FleetStep
from camservo.io.devices import RobotEntry

# What a robot is doing, as the page shows it; `reason` says why it stands.
UNKNOWN = "unidentified"  # no track is its own: it is held still until a probe finds it


def robot_views(step: FleetStep, names: list[str]) -> dict[str, dict]:
    """Each robot's part of one pass of the fleet loop, as the page's JSON; the robots
    of names that the loop does not drive (no path) stand, "not driven"."""
    views: dict[str, dict] = {n: {"state": "not driven"} for n in names}
    for name, track in step.tracks.items():
        pose, command = step.poses.get(name), step.commands[name]
        reason = step.reasons.get(name)
        if name in step.done:
            state = "done"
        elif track is None:
            state = UNKNOWN
        elif not command.is_zero:
            state = "driving"
        else:
            state = "holding" if reason else "standing"
        view: dict[str, object] = {
            "track": track,
            "state": state,
            "reason": reason,
            "command": {"v_mps": command.v_mps, "omega_radps": command.omega_radps},
            "pose": None,
        }
        if pose is not None:
            view["pose"] = {
                "box_xyxy_px": list(pose.box.xyxy_px),
                "u_px": pose.u_px,
                "v_px": pose.v_px,
                "phi_rad": pose.phi_rad,
                "heading_confidence": pose.heading_confidence,
            }
        views[name] = view
    return views


def robot_listing(names: list[str], entries: list[RobotEntry]) -> list[dict[str, object]]:
    """Each robot's name, model and key (None where the deployment does not say)."""
    listed = {e.name: e for e in entries}
    out = []
    for name in names:
        entry = listed.get(name)
        out.append(
            {
                "name": name,
                "model": (entry.model or None) if entry is not None else None,
                "key": entry.key if entry is not None else None,
            }
        )
    return out
