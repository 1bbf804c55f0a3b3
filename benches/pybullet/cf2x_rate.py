"""PyBullet beside our physics: the per-step work of gym-pybullet-drones' CtrlAviary for cf2x
quadrotors (240 Hz PyBullet, 48 Hz DSLPID in numpy), timed on this machine.

gym-pybullet-drones itself is not on the package registries, so this is its loop as
data/pybullet/README.md specifies it ("What gym-pybullet-drones applies at each physics step",
"Simulation settings"): the same PyBullet calls per physics step (four rotor forces and the yaw
torque on the rotor and centre-of-mass links; with ground effect, drag and downwash, the
kinematics re-read before every step, ground effect from the rotor links' heights, drag from the
previous tick's RPMs at the first step, downwash from every drone above), the kinematics read
after every tick, and DSLPIDControl's arithmetic. One difference, which makes this loop faster
than gym-pybullet-drones: DSLPIDControl turns its target rotation into Euler angles and back
with scipy's Rotation, a round trip that returns the matrix it was given; here the matrix is kept.

Before it times anything, the script checks the loop against the steps and ground cases of
data/pybullet, in both physics modes (`check`), and exits non-zero unless it matches them: the
loop timed is the one that reproduced them.

    python cf2x_rate.py check              # the check alone
    python cf2x_rate.py rate [--quick]     # the check, then one table row per drone count

The timed cases mirror benches/benches/physics.rs: drones on a 4 x 4 grid 1 m apart in layers
0.5 m apart, each commanded to circle slowly about its starting point, ground effect, drag and
downwash on, one thread, 48 ticks of warm-up, then ticks for a wall-time budget (2 s; 0.2 s with
--quick).
"""

import argparse
import csv
import math
import sys
import time
from pathlib import Path

import numpy as np
import pybullet as p
import pybullet_data

HERE = Path(__file__).resolve().parent
REFERENCE = HERE.parent.parent / "data" / "pybullet"

# cf2x and the aerodynamic coefficients: data/pybullet/README.md, docs/flight-model.md.
MASS, GRAVITY = 0.027, 9.8
KF, KM = 3.16e-10, 7.94e-12
PROP_RADIUS = 0.0231348
GROUND_COEFF, GROUND_H_CLIP = 11.36859, 0.0377637
DRAG_COEFF = np.array([9.1785e-7, 9.1785e-7, 10.311e-7])
DOWNWASH = (2267.18, 0.16, -0.11)
MAX_RPM = math.sqrt(2.25 * MASS * GRAVITY / (4 * KF))
PHYSICS_HZ, CONTROL_HZ = 240, 48
STEPS_PER_TICK = PHYSICS_HZ // CONTROL_HZ

# DSLPIDControl for cf2x (the README's "Controller").
# In velocity mode only the velocity gain D_FOR acts (P_FOR and I_FOR multiply a zero error).
D_FOR = np.array([0.2, 0.2, 0.5])
P_TOR, I_TOR, D_TOR = np.array([70000.0, 70000.0, 60000.0]), np.array([0.0, 0.0, 500.0]), np.array([20000.0, 20000.0, 12000.0])
PWM2RPM_SCALE, PWM2RPM_CONST = 0.2685, 4070.3
MIN_PWM, MAX_PWM = 20000, 65535
MIXER = np.array([[-0.5, -0.5, -1], [-0.5, 0.5, 1], [0.5, 0.5, -1], [0.5, -0.5, 1]])

# How far `check` may find the loop from the reference. The CSVs print 9 significant digits, RPMs
# to 1e-4, and the controller's RPMs match to that. Replaying the printed RPMs open loop amplifies
# their rounding over the 6 s of the steps cases, so the position tolerance is loose enough for
# that, and tight enough that a drag, ground-effect or reaction-torque coefficient a few percent
# off fails it.
CHECK_RPM, CHECK_POSITION_M = 1e-3, 1e-4


class Dslpid:
    """DSLPIDControl.computeControl in velocity mode: the target position is the current one."""

    def __init__(self):
        self.integral_rpy = np.zeros(3)
        self.last_rpy = np.zeros(3)

    def rpm(self, dt, pos, quat, vel, target_vel):
        rotation = np.array(p.getMatrixFromQuaternion(quat)).reshape(3, 3)
        rpy = np.array(p.getEulerFromQuaternion(quat))
        # Position loop: with no position error its P and I terms stay zero.
        target_thrust = D_FOR * (target_vel - vel) + np.array([0, 0, MASS * GRAVITY])
        scalar_thrust = max(0.0, float(np.dot(target_thrust, rotation[:, 2])))
        thrust = (math.sqrt(scalar_thrust / (4 * KF)) - PWM2RPM_CONST) / PWM2RPM_SCALE
        z_axis = target_thrust / np.linalg.norm(target_thrust)
        x_c = np.array([math.cos(rpy[2]), math.sin(rpy[2]), 0.0])
        y_axis = np.cross(z_axis, x_c) / np.linalg.norm(np.cross(z_axis, x_c))
        x_axis = np.cross(y_axis, z_axis)
        target_rotation = np.vstack([x_axis, y_axis, z_axis]).transpose()
        # Attitude loop.
        error = target_rotation.transpose() @ rotation - rotation.transpose() @ target_rotation
        rot_e = np.array([error[2, 1], error[0, 2], error[1, 0]])
        rate_e = -(rpy - self.last_rpy) / dt
        self.last_rpy = rpy
        self.integral_rpy = np.clip(self.integral_rpy - rot_e * dt, -1500.0, 1500.0)
        self.integral_rpy[0:2] = np.clip(self.integral_rpy[0:2], -1.0, 1.0)
        torques = np.clip(-P_TOR * rot_e + D_TOR * rate_e + I_TOR * self.integral_rpy, -3200, 3200)
        pwm = np.clip(thrust + MIXER @ torques, MIN_PWM, MAX_PWM)
        return np.clip(PWM2RPM_SCALE * pwm + PWM2RPM_CONST, 0, MAX_RPM)


class Aviary:
    """PyBullet in DIRECT mode with `len(starts)` cf2x drones at rest, as CtrlAviary sets it up."""

    def __init__(self, starts, aero):
        self.client = p.connect(p.DIRECT)
        p.setGravity(0, 0, -GRAVITY, physicsClientId=self.client)
        p.setTimeStep(1.0 / PHYSICS_HZ, physicsClientId=self.client)
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=self.client)
        p.loadURDF("plane.urdf", physicsClientId=self.client)
        level = p.getQuaternionFromEuler([0, 0, 0])
        self.drones = [
            p.loadURDF(str(HERE / "cf2x.urdf"), start, level, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=self.client)
            for start in starts
        ]
        self.aero = aero
        self.controllers = [Dslpid() for _ in self.drones]
        self.last_rpm = np.zeros((len(self.drones), 4))
        self.read_kinematics()

    def close(self):
        p.disconnect(self.client)

    def read_kinematics(self):
        c = self.client
        self.pos, self.quat, self.rpy, self.vel = [], [], [], []
        for d in self.drones:
            pos, quat = p.getBasePositionAndOrientation(d, physicsClientId=c)
            vel, _ = p.getBaseVelocity(d, physicsClientId=c)
            self.pos.append(np.array(pos))
            self.quat.append(np.array(quat))
            self.rpy.append(np.array(p.getEulerFromQuaternion(quat)))
            self.vel.append(np.array(vel))

    def tick(self, target_vels):
        """One control tick: DSLPID per drone, then the RPMs held for five physics steps."""
        rpm = np.array([
            ctl.rpm(1.0 / CONTROL_HZ, self.pos[i], self.quat[i], self.vel[i], target_vels[i]) for i, ctl in enumerate(self.controllers)
        ])
        self.apply(rpm)
        return rpm

    def apply(self, rpm):
        c, frame = self.client, p.LINK_FRAME
        for _ in range(STEPS_PER_TICK):
            if self.aero:
                self.read_kinematics()
            for i, d in enumerate(self.drones):
                forces = rpm[i] ** 2 * KF
                torques = rpm[i] ** 2 * KM
                for rotor in range(4):
                    p.applyExternalForce(d, rotor, [0, 0, forces[rotor]], [0, 0, 0], frame, physicsClientId=c)
                yaw_torque = -torques[0] + torques[1] - torques[2] + torques[3]
                p.applyExternalTorque(d, 4, [0, 0, yaw_torque], frame, physicsClientId=c)
                if self.aero:
                    self.ground_effect(i, rpm[i])
                    self.drag(i, self.last_rpm[i])
                    self.downwash(i)
            p.stepSimulation(physicsClientId=c)
            self.last_rpm = rpm
        self.read_kinematics()

    def ground_effect(self, i, rpm):
        c, d = self.client, self.drones[i]
        links = p.getLinkStates(d, linkIndices=[0, 1, 2, 3, 4], computeLinkVelocity=1, computeForwardKinematics=1, physicsClientId=c)
        heights = np.clip(np.array([links[r][0][2] for r in range(4)]), GROUND_H_CLIP, np.inf)
        forces = rpm ** 2 * KF * GROUND_COEFF * (PROP_RADIUS / (4 * heights)) ** 2
        if abs(self.rpy[i][0]) < math.pi / 2 and abs(self.rpy[i][1]) < math.pi / 2:
            for rotor in range(4):
                p.applyExternalForce(d, rotor, [0, 0, forces[rotor]], [0, 0, 0], p.LINK_FRAME, physicsClientId=c)

    def drag(self, i, rpm):
        rotation = np.array(p.getMatrixFromQuaternion(self.quat[i])).reshape(3, 3)
        factors = -DRAG_COEFF * np.sum(2 * np.pi * rpm / 60)
        force = rotation.T @ (factors * self.vel[i])
        p.applyExternalForce(self.drones[i], 4, force, [0, 0, 0], p.LINK_FRAME, physicsClientId=self.client)

    def downwash(self, i):
        c1, c2, c3 = DOWNWASH
        for j in range(len(self.drones)):
            dz = self.pos[j][2] - self.pos[i][2]
            dxy = np.linalg.norm(self.pos[j][0:2] - self.pos[i][0:2])
            if dz > 0 and dxy < 10:
                alpha = c1 * (PROP_RADIUS / (4 * dz)) ** 2
                beta = c2 * dz + c3
                force = [0, 0, -alpha * np.exp(-0.5 * (dxy / beta) ** 2)]
                p.applyExternalForce(self.drones[i], 4, force, [0, 0, 0], p.LINK_FRAME, physicsClientId=self.client)


# The reference cases checked, and whether ground effect, drag and downwash are on in each.
CHECKED = [(f"{case}_{physics}", physics != "pyb") for case in ("steps", "ground") for physics in ("pyb", "pyb_gnd_drag_dw")]


def check():
    """Checks the loop against the reference cases: DSLPID fed the reference states must give the
    reference RPMs, and PyBullet driven open loop by the reference RPMs from the first row must
    follow the reference positions. Returns, per case, the largest RPM error and the largest
    position error (m)."""
    worst = {}
    for name, aero in CHECKED:
        with open(REFERENCE / f"{name}.csv") as f:
            rows = list(csv.DictReader(f))
        column = lambda row, keys: np.array([float(row[k]) for k in keys.split()])
        aviary, controller = Aviary([column(rows[0], "x y z")], aero), Dslpid()
        rpm_error, position_error = 0.0, 0.0
        for row, after in zip(rows, rows[1:]):
            rpm = column(row, "rpm0 rpm1 rpm2 rpm3")
            computed = controller.rpm(1.0 / CONTROL_HZ, column(row, "x y z"), column(row, "qx qy qz qw"), column(row, "vx vy vz"), column(row, "tvx tvy tvz"))
            rpm_error = max(rpm_error, float(np.abs(computed - rpm).max()))
            aviary.apply(np.array([rpm]))
            position_error = max(position_error, float(np.linalg.norm(aviary.pos[0] - column(after, "x y z"))))
        aviary.close()
        worst[name] = (rpm_error, position_error)
    return worst


def matches_reference(worst):
    """Whether `check`'s errors are all within the limits."""
    return all(r <= CHECK_RPM and e <= CHECK_POSITION_M for r, e in worst.values())


def grid(n):
    """benches/benches/physics.rs's layout."""
    return [[(i % 4) - 1.5, ((i // 4) % 4) - 1.5, 0.5 + 0.5 * (i // 16)] for i in range(n)]


# benches/benches/physics.rs's commands: m/s along the circle, its period (s), the hold gain (1/s).
CIRCLE_SPEED, CIRCLE_PERIOD_S, HOLD_GAIN = 0.05, 10.0, 1.0
MAX_SPEED = 0.5


def circling(aviary, tick, starts):
    """benches/benches/physics.rs's commands: slow circles about each drone's starting point."""
    turned = 2 * math.pi * tick / (CONTROL_HZ * CIRCLE_PERIOD_S)
    commands = []
    for i, start in enumerate(starts):
        heading = i + turned
        velocity = np.array([math.cos(heading), math.sin(heading), 0.0]) * CIRCLE_SPEED + (np.array(start) - aviary.pos[i]) * HOLD_GAIN
        speed = np.linalg.norm(velocity)
        commands.append(velocity * min(1.0, MAX_SPEED / speed) if speed > 0 else velocity)
    return commands


def rate(n, budget_s):
    starts = grid(n)
    aviary = Aviary(starts, aero=True)
    ticks = 0
    for _ in range(CONTROL_HZ):
        aviary.tick(circling(aviary, ticks, starts))
        ticks += 1
    start, timed = time.perf_counter(), 0
    while time.perf_counter() - start < budget_s:
        aviary.tick(circling(aviary, ticks, starts))
        ticks += 1
        timed += 1
    seconds = time.perf_counter() - start
    aviary.close()
    return timed / seconds


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("mode", choices=["check", "rate"])
    parser.add_argument("--quick", action="store_true", help="0.2 s per case instead of 2 s")
    args = parser.parse_args()
    worst = check()
    for name, (rpm_error, position_error) in worst.items():
        print(f"{name}: largest RPM error {rpm_error:.1e}, largest position error open loop {position_error:.1e} m", file=sys.stderr)
    if not matches_reference(worst):
        print(f"cf2x_rate: off the reference by more than {CHECK_RPM} RPM or {CHECK_POSITION_M} m; nothing timed", file=sys.stderr)
        return 1
    if args.mode == "rate":
        budget = 0.2 if args.quick else 2.0
        print("| drones | ticks/s | µs/tick | sim s / wall s |")
        print("|---:|---:|---:|---:|")
        for n in (1, 5, 16, 64):
            r = rate(n, budget)
            print(f"| {n} | {r:.0f} | {1e6 / r:.1f} | {r / CONTROL_HZ:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
