"""Drive the Rust controller from a plain Python loop against your own simulator.

The "simulator" here is written the way Fossen's Python Vehicle Simulator (PVS) writes vehicles:
a `dynamics(eta, nu, tau)` function of NumPy matrices, stepped with RK4 at a fine step inside each
0.1 s control period. Its model is the shipped BlueROV2 Heavy's (M, C(nu), D(nu), g(eta) from the
package) — replace `dynamics` with your own vehicle. The controller is given M and nothing else.

    python pvs_loop.py
"""
import numpy as np

import digital_sg_adaptive as dsa

vehicle = dsa.Vehicle.preset("bluerov2_heavy_vonbenzon2022")
M = vehicle.mass_matrix()
M_inv = np.linalg.inv(M)


def dynamics(eta, nu, tau):
    """PVS style: (eta_dot, nu_dot) of Fossen's model, M nu' + C nu + D nu + g = tau."""
    nu_dot = M_inv @ (tau - vehicle.coriolis(nu) @ nu - vehicle.damping(nu) @ nu - vehicle.restoring(eta))
    return dsa.j_matrix(eta) @ nu, nu_dot


def rk4(eta, nu, tau, dt):
    k1 = dynamics(eta, nu, tau)
    k2 = dynamics(eta + dt / 2 * k1[0], nu + dt / 2 * k1[1], tau)
    k3 = dynamics(eta + dt / 2 * k2[0], nu + dt / 2 * k2[1], tau)
    k4 = dynamics(eta + dt * k3[0], nu + dt * k3[1], tau)
    return (eta + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
            nu + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]))


def reference(t):
    """A 2 m surge and 0.5 m descent in 20 s (minimum jerk), then hold: (eta_r, eta_dot_r)."""
    s = min(t / 20.0, 1.0)
    p, dp = 10 * s**3 - 15 * s**4 + 6 * s**5, (30 * s**2 - 60 * s**3 + 30 * s**4) / 20.0 * (t < 20.0)
    return (np.array([2.0 * p, 0.0, 5.0 + 0.5 * p, 0.0, 0.0, 0.0]),
            np.array([2.0 * dp, 0.0, 0.5 * dp, 0.0, 0.0, 0.0]))


controller = dsa.Controller(M)  # the field preset "robust", h = 0.1 s, 0.06 s of delay declared
h, lead = controller.period, controller.lead  # it wants the reference at t + lead
eta, nu = np.array([0.1, -0.1, 5.05, 0.0, 0.0, 0.05]), np.zeros(6)
for k in range(400):
    t = k * h
    tau = controller.step(eta, nu, reference(t + lead), reference(t + lead + h))
    for _ in range(10):  # the simulator's own step: 0.01 s
        eta, nu = rk4(eta, nu, tau, h / 10)
    if k % 50 == 0:
        d = controller.diagnostics()
        print(f"t = {t:5.1f} s   |eta~| = {np.linalg.norm(d['eta_tilde']):.2e}   |tau| = {np.linalg.norm(tau):6.2f} N   {d['branch']}")
print(f"final |eta - eta_r| = {np.linalg.norm(eta - reference(400 * h)[0]):.2e} m")
