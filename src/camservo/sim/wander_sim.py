"""Geofenced wandering of the simulated robot, with the deployment's own detector.

The simulated operator draws the geofence (the room's drive area as seen by the camera)
when the deployment has none; the robot then wanders on the trained detector and the
spin calibration alone. Ground truth goes into the recording for evaluation only.
"""

from __future__ import annotations

from camservo.config import load_json, write_json
from camservo.deployment import Deployment
from camservo.io.recording import Recorder
from camservo.sim.devices import SimCamera, SimRobot
from camservo.sim.operator import drive_area_geofence
from camservo.sim.world import Simulation
from camservo.wander.controller import WanderController
from camservo.wander.geofence import Geofence
from camservo.wander.real import load_rotation_and_detector
from camservo.wander.run import WanderSummary, run_wander


def wander_in_sim(deploy: Deployment, minutes: float) -> WanderSummary:
    cfg = deploy.load_config()
    rotation, detector = load_rotation_and_detector(deploy)
    sim = Simulation(cfg.sim)
    with sim:
        if not deploy.geofence.exists():
            write_json(drive_area_geofence(sim.room, sim.camera), deploy.geofence)
        fence = load_json(deploy.geofence, Geofence, "geofence")
        camera = SimCamera(sim)
        controller = WanderController(fence, rotation, cfg.wander)

        def record_truth(rec: Recorder) -> None:
            if camera.last_truth_for_evaluation is not None:
                rec.write_truth(camera.last_truth_for_evaluation)

        return run_wander(
            camera,
            SimRobot(sim),
            detector,
            controller,
            deploy.wander_recording,
            minutes * 60.0,
            record_truth,
        )
