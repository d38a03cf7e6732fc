"""Forward-speed error of the in-loop legged filter (sim.closed_loop.sensing.EstimateFeedback)
on open-loop trots at other CPG frequencies and hip amplitudes: the numbers quoted in
sim/closed_loop/sensing.py. Run: ``python scratch/in_loop_speed_bias.py``.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from estimation.conventions import quat_to_rpy
from sim.closed_loop.sensing import EstimateFeedback
from sim.cpg import Cpg, load_preset, preset_path
from sim.scenarios.trot import trot_world
from sim.servo import ServoBank
from sim.truth import TruthRecorder

GAIT = load_preset(preset_path("trot_2p5hz"))


def run(variant: str, f_hz: float, hip_rad: float, seed: int = 11, duration_s: float = 12.0):
    """Mean true speed, and bias and RMSE of the cycle-averaged estimate after 3 s."""
    cpg_p = dataclasses.replace(GAIT.cpg, frequency_hz=f_hz, hip_amplitude_rad=hip_rad)
    gait = dataclasses.replace(GAIT, cpg=cpg_p)
    world = trot_world(gait, variant)
    cpg = Cpg(gait.cpg, np.random.default_rng(seed))
    servos = ServoBank(gait.servo, np.zeros(8))
    n = int(duration_s / world.dt_s)
    fb = EstimateFeedback(world, seed=seed, nstep=n)
    rec = TruthRecorder(world, n)
    per = round(servos.dt_s / world.dt_s)
    m, d = world.model, world.data
    tv, tq = world.sensor_slice("trunk_linvel_w"), world.sensor_slice("trunk_quat")
    est, tru = [], []
    for _ in range(n // per):
        t = d.time
        obs = fb.observe(t)
        sp = cpg.step(servos.dt_s)
        cmd = sp.copy()
        world.set_servo_targets(servos.update(sp))
        fb.on_command(t, cmd, cpg.warped_phase_rad(), cpg.amp)
        for _ in range(per):
            mujoco.mj_step(m, d)
            rec.rows[rec.count] = world.sensordata
            rec.count += 1
        fb.after_physics(rec.rows[rec.count - per : rec.count])
        row = rec.rows[rec.count - per]
        yaw = quat_to_rpy(row[tq])[2]
        v = row[tv]
        tru.append(np.cos(yaw) * v[0] + np.sin(yaw) * v[1])
        est.append(obs.forward_speed_mps if obs.valid else np.nan)
    ker = np.ones(round(1.0 / f_hz / 0.01)) / round(1.0 / f_hz / 0.01)  # one gait cycle
    e = np.convolve(np.array(est), ker, "valid")[300:]
    tt = np.convolve(np.array(tru), ker, "valid")[300:]
    return tt.mean(), (e - tt).mean(), np.sqrt(((e - tt) ** 2).mean())


if __name__ == "__main__":
    for variant in ("rigid", "velcro"):
        for f, hip in ((2.5, 0.3), (2.0, 0.3), (3.0, 0.3), (2.5, 0.2), (2.5, 0.4)):
            mean, bias, rmse = run(variant, f, hip)
            print(f"{variant} f={f} hip={hip}: v {mean:.3f}, bias {bias:+.3f}, rmse {rmse:.3f}")
