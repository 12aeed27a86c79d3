"""The drive train's energy balance, electrical and mechanical (robot_envs.sim.drive, issue 21), against an independent
oracle.

The DriveTrain is stepped directly — three joints (small, medium, large), a command sequence with bursts at the
current ceiling that drive the voltage into saturation, and a link motion imposed by the test — so that nothing but
the drive's own discretization is in the books: no PyBullet integration error, no joint limit or friction.

Electrical side. The drive holds i_ref and the back-EMF E = K q̇_m (the motor speed at the step's start) over a step
and solves the PI current loop exactly (a matrix exponential), or, where the start-of-step voltage exceeds V_max, the
RL circuit at ±V_max with the integral frozen (and clipped to ±V_max). The oracle integrates that circuit —
L di/dt = V − R i − E, V = k_pi(i_ref − i) + z, ż = k_ii(i_ref − i) (or V = ±V_max, ż = 0), gains k_pi = L ω_ci,
k_ii = R ω_ci from the motor's data — with scipy's DOP853 (no matrix of the code reused), running on its own state
beside the drive, and accumulates ∫V i dt and ∫R i² dt. Multiplying the circuit by i gives, exactly for held inputs,

    ∫V i dt = ∫R i² dt + ½L(i_end² − i_0²) + Σ_k E_k ∫_k i dt,    E_k ∫_k i dt = K q̇_m,k ī_k dt,

with i_end and ī_k (the step's mean current, τ_m = K ī) the drive's. The current loop is not approximated, so the
tolerance is the oracle's: DOP853 at rtol 1e-12 per step over 1500 steps, bound 1e-9 of the energy throughput
∫|V i| dt (measured: ≤ 3e-15).

Mechanical side. Over a step the rotor is pushed by the constant K ī; its position moves by Δq_m (dt × the step's
end speed: the symplectic Euler both the drive, elastic, and PyBullet, rigid, take), so the air-gap work the rotor
receives is K ī Δq_m, and the books are rotor kinetic energy ½J_m q̇_m², the viscous loss D_m q̇_m² dt at the speed
the step moves with, the spring's ½k_el x² and its damping d_el (Δx/dt)² dt (elastic, twist x = q_m − n q) and the
work delivered to the link (rigid τ_l Δq; elastic n τ_lm Δq). Written out, the schemes' residual per step is

    rigid:   ½ n²J_m Δq̇² − n²D_m Δq̇ q̇⁺ dt                 (kinetic energy of the step's jump; friction at the start speed)
    elastic: ½ J_m Δq̇_m² − ½ k_el Δx² + d_el(ẋ − Δx/dt)Δx    (the same jump; spring and damper at the start-of-step twist)

O(dt²) per step, O(dt) over a run; the books close on their sum to roundoff (1e-10 of the throughput; measured
≤ 8e-15), and the sum is the schemes' energy error: 0.4–0.7 % of the work rigid, 0.2–1.0 % elastic (bound 2 %; the
sum of its absolute values would be 7–30 % on the elastic drive, whose rotor rings at its transmission mode and whose
symplectic error cancels over a period). Between the two sides the back-EMF's hold: the circuit delivers
K ī q̇_m,k dt, the rotor takes K ī Δq_m, K ī (q̇_m,k dt − Δq_m) per step apart: 0.1–0.5 % of the air-gap work rigid,
0.8–3.3 % elastic. Supply to link, both together: below 5 % (measured 0.7–0.9 % rigid, 1.0–2.3 % elastic).

The ideal current source (current_bandwidth=None) has no circuit state (i jumps to i_ref): it has no electrical books.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from robot_envs.sim.drive import DriveTrain
from robot_envs.sim.drive_params import GEARS, MOTORS, JointDrive

DT = 1e-3
STEPS = 1500
SIZES = ("small", "medium", "large")
#: The imposed link motion q(t) = A sin(ωt) (rad, per joint): 3.4–5.5 rad/s at the link, 340–550 rad/s at the rotor,
#: where the back-EMF takes most of the supply voltage (with the ceiling's current, every joint's voltage saturates).
AMPLITUDE = np.array([0.55, 0.8, 0.45])
OMEGA = 2 * np.pi * np.array([1.0, 1.1, 1.2])
#: The oracle's accuracy and the electrical bound (a share of ∫|V i| dt).
RTOL, ELECTRICAL_BOUND = 1e-12, 1e-9


def drives():
    return [JointDrive(MOTORS[s], GEARS[s]) for s in SIZES]


def command(k: int, ceiling: np.ndarray) -> np.ndarray:
    """Joint-side τ_c: a third of the ceiling as a sine, bursts beyond the ceiling (the drive clips them) of both signs."""
    t = k * DT
    tau = 0.3 * ceiling * np.sin(2 * np.pi * 3.0 * t + np.array([0.0, 1.0, 2.0]))
    if 0.20 <= t < 0.30 or 0.75 <= t < 0.80:
        tau = 1.5 * ceiling
    elif 0.45 <= t < 0.55 or 1.10 <= t < 1.20:
        tau = -1.5 * ceiling
    return tau


class CircuitOracle:
    """The PI current loop and its RL circuit integrated by DOP853 with ∫V i, ∫R i², per joint; its own state."""

    def __init__(self, ds, i0, z0):
        m = [d.motor for d in ds]
        self.L = np.array([x.inductance for x in m])
        self.R = np.array([x.resistance for x in m])
        self.V_max = np.array([x.supply_voltage for x in m])
        w = np.array([d.current_bandwidth for d in ds])
        self.kp, self.ki = self.L * w, self.R * w  # the notes' zero on the electrical pole
        self.i, self.z = np.array(i0, float), np.array(z0, float)
        self.energy_in = np.zeros(len(ds))
        self.copper = np.zeros(len(ds))
        self.throughput = np.zeros(len(ds))
        self.saturated_steps = np.zeros(len(ds), int)

    def step(self, i_ref, emf):
        nj = len(self.i)
        v0 = self.kp * (i_ref - self.i) + self.z
        sat = np.abs(v0) > self.V_max
        held = np.sign(v0) * self.V_max

        def rhs(_, y):
            i, z = y[:nj], y[nj:2 * nj]
            v = np.where(sat, held, self.kp * (i_ref - i) + z)
            return np.concatenate([(v - self.R * i - emf) / self.L, np.where(sat, 0.0, self.ki * (i_ref - i)),
                                   v * i, self.R * i**2, np.abs(v * i)])

        y0 = np.concatenate([self.i, self.z, np.zeros(3 * nj)])
        sol = solve_ivp(rhs, (0.0, DT), y0, method="DOP853", rtol=RTOL, atol=1e-15)
        y = sol.y[:, -1]
        self.i = y[:nj]
        self.z = np.where(sat, np.clip(self.z, -self.V_max, self.V_max), y[nj:2 * nj])
        self.energy_in += y[2 * nj:3 * nj]
        self.copper += y[3 * nj:4 * nj]
        self.throughput += y[4 * nj:]
        self.saturated_steps += sat


def run(kind: str):
    """The drive stepped STEPS times under `command` on the imposed link motion; the books of both sides (J per joint)."""
    ds = drives()
    n = np.array([d.n for d in ds])
    J_m, D_m, K = (np.array([f(d) for d in ds]) for f in (lambda d: d.J_m, lambda d: d.D_m, lambda d: d.K))
    k_el, d_el = np.array([d.k_el for d in ds]), np.array([d.d_el for d in ds])
    L = np.array([d.motor.inductance for d in ds])
    ceiling = np.array([d.i_max * d.n * d.K for d in ds])
    link_acc = {}
    # rigid: the test is the arm, its acceleration the imposed one (what the ABA would return for such an arm)
    train = DriveTrain(kind, ds, DT, armature_dynamics=(lambda q, qd, tau: link_acc["now"]) if kind == "rigid" else None)
    q, qd = np.zeros(3), AMPLITUDE * OMEGA
    train.reset(q, qd)
    oracle = CircuitOracle(ds, train.current, train.integral)
    i0 = train.current.copy()

    def motor(q, qd):
        return (n * q, n * qd) if kind == "rigid" else (train.q_m.copy(), train.qd_m.copy())

    qm0, qdm0 = motor(q, qd)
    x0 = qm0 - n * q
    books = {k: np.zeros(3) for k in ("airgap_circuit", "airgap_rotor", "viscous", "damping", "link", "scheme", "hold")}
    for k in range(STEPS):
        qm, qdm = motor(q, qd)
        acc = -AMPLITUDE * OMEGA**2 * np.sin(OMEGA * k * DT)
        link_acc["now"] = acc
        tau_c = command(k, ceiling)
        tau_l = train.link_torque(tau_c, q, qd).copy()
        i_mean = train.mean_current.copy()
        oracle.step(np.clip(tau_c, -ceiling, ceiling) / (n * K), K * qdm)
        qd1 = qd + DT * acc  # the link's semi-implicit Euler, as PyBullet's
        q1 = q + DT * qd1
        qm1, qdm1 = motor(q1, qd1)
        dqm, dqdm = qm1 - qm, qdm1 - qdm
        books["airgap_circuit"] += K * i_mean * qdm * DT
        books["airgap_rotor"] += K * i_mean * dqm
        books["viscous"] += D_m * (dqm / DT) ** 2 * DT
        books["hold"] += K * i_mean * (qdm * DT - dqm)
        if kind == "rigid":
            books["link"] += tau_l * (q1 - q)
            books["scheme"] += 0.5 * J_m * dqdm**2 - D_m * dqdm * qdm1 * DT
        else:
            x, x1 = qm - n * q, qm1 - n * q1
            dx = x1 - x
            books["damping"] += d_el * (dx / DT) ** 2 * DT
            books["link"] += n * train.tau_lm * (q1 - q)
            books["scheme"] += 0.5 * J_m * dqdm**2 - 0.5 * k_el * dx**2 + d_el * (qdm - n * qd - dx / DT) * dx
        q, qd = q1, qd1
    qm, qdm = motor(q, qd)
    books["kinetic"] = 0.5 * J_m * (qdm**2 - qdm0**2)
    books["spring"] = 0.5 * k_el * ((qm - n * q) ** 2 - x0**2) if kind == "elastic" else np.zeros(3)
    books["magnetic"] = 0.5 * L * (train.current**2 - i0**2)
    books["energy_in"], books["copper"], books["throughput"] = oracle.energy_in, oracle.copper, oracle.throughput
    books["saturated_share"] = oracle.saturated_steps / STEPS
    books["oracle_current"] = oracle.i
    books["drive_current"] = train.current.copy()
    return books


def electrical_residual(b):
    return b["energy_in"] - b["copper"] - b["magnetic"] - b["airgap_circuit"]


def mechanical_residual(b):
    return b["airgap_rotor"] - b["kinetic"] - b["viscous"] - b["spring"] - b["damping"] - b["link"]


@pytest.fixture(scope="module", params=["rigid", "elastic"])
def books(request):
    return request.param, run(request.param)


def test_the_run_saturates_and_moves(books):
    """The books are worth checking: every joint's voltage saturates on some steps, and its energy goes both ways."""
    _, b = books
    assert np.all(b["saturated_share"] > 0.01) and np.all(b["saturated_share"] < 0.5)
    assert np.all(b["throughput"] > 1.5 * np.abs(b["energy_in"]))  # power flows back to the supply too (braking)


def test_electrical_energy_balance(books):
    """∫V i dt (oracle) = ∫R i² dt (oracle) + ½L Δi² + Σ K ī q̇_m dt (the drive's i and ī) within 1e-9 of ∫|V i| dt."""
    _, b = books
    assert np.all(np.abs(electrical_residual(b)) < ELECTRICAL_BOUND * b["throughput"])
    # the oracle ran on its own state: at the end it holds the drive's current
    assert np.allclose(b["oracle_current"], b["drive_current"], rtol=1e-8, atol=1e-9)


def test_mechanical_energy_balance(books):
    """Air-gap work on the rotor = Δ rotor kinetic + viscous loss (+ Δ spring + damping loss) + work to the link + the
    schemes' O(dt) residual written out per step (module docstring), to roundoff; that residual below 2 % of the work."""
    _, b = books
    assert np.all(np.abs(mechanical_residual(b) - b["scheme"]) < 1e-10 * b["throughput"])
    assert np.all(np.abs(b["scheme"]) < 0.02 * np.abs(b["airgap_rotor"]))


def test_supply_to_link_energy_chain(books):
    """∫V i dt = copper + magnetic + rotor, spring and loss books + work to the link + the two discretization terms
    (the back-EMF's one-step hold, the mechanical schemes' residual), within the electrical bound; the two together
    below 5 % of the air-gap work."""
    _, b = books
    gap = b["energy_in"] - b["copper"] - b["magnetic"] - b["kinetic"] - b["viscous"] - b["spring"] - b["damping"] - b["link"]
    assert np.all(np.abs(gap - b["hold"] - b["scheme"]) < ELECTRICAL_BOUND * b["throughput"])
    assert np.all(np.abs(b["hold"] + b["scheme"]) < 0.05 * np.abs(b["airgap_circuit"]))
