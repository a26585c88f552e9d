"""One SPlisHSPlasH run of its 2D dam break (DamBreakModel_2D.json, DFSPH), headless, timed.

Run by compare.py in a child process, so that OMP_NUM_THREADS (set by the parent) fixes the
thread count and the import's LD_PRELOAD applies. Prints one JSON line:
{"steps", "fluid_particles", "init_seconds", "loop_seconds", "simulated_time"}.

The loop time is measured between the ends of the first and the last step (the time-step
callback), scaled by steps/(steps − 1): SPlisHSPlasH builds its boundary volume map (≈ 10 s,
independent of the fluid resolution) inside `runSimulation`, before the first step, and that
set-up is reported as init_seconds instead.
"""

import argparse
import json
import os
import sys
import tempfile
import time


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--radius", type=float, required=True, help="particle radius [m]")
    parser.add_argument("--end", type=float, required=True, help="simulated end time [s]")
    args = parser.parse_args()

    import pysplishsplash as sph

    data = os.path.join(os.path.dirname(sys.executable), "data")
    with open(os.path.join(data, "Scenes", "DamBreakModel_2D.json")) as f:
        scene = json.load(f)
    config = scene["Configuration"]
    config["pause"] = False
    config["particleRadius"] = args.radius
    config["stopAt"] = args.end
    for key in ("enablePartioExport", "enableVTKExport", "enableRigidBodyExport", "enableRigidBodyVTKExport", "enableStateExport"):
        config[key] = False
    for body in scene.get("RigidBodies", []):
        body["geometryFile"] = os.path.join(data, "models", os.path.basename(body["geometryFile"]))

    with tempfile.TemporaryDirectory(prefix="cmps-sph-") as work:
        scene_file = os.path.join(work, "DamBreakModel_2D.json")
        with open(scene_file, "w") as f:
            json.dump(scene, f)
        steps = [0]
        stamps = [None, None]

        def count():
            steps[0] += 1
            now = time.perf_counter()
            if stamps[0] is None:
                stamps[0] = now
            stamps[1] = now

        base = sph.Exec.SimulatorBase()
        started = time.perf_counter()
        base.init(sceneFile=scene_file, useCache=False, outputDir=os.path.join(work, "out"), initialPause=False, useGui=False, stopAt=args.end)
        base.setTimeStepCB(count)
        base.initSimulation()
        base.runSimulation()
        simulation = sph.Simulation.getCurrent()
        fluid = sum(simulation.getFluidModel(k).numActiveParticles() for k in range(simulation.numberOfFluidModels()))
        simulated = sph.TimeManager.getCurrent().getTime()
        base.cleanup()
    n = steps[0]
    per_step = (stamps[1] - stamps[0]) / (n - 1) if n > 1 else 0.0
    print(json.dumps({
        "steps": steps[0],
        "fluid_particles": fluid,
        "init_seconds": stamps[0] - started - per_step,
        "loop_seconds": per_step * steps[0],
        "simulated_time": simulated,
    }))


if __name__ == "__main__":
    main()
