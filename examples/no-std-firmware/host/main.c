/* The firmware skeleton on the host: links libdsa_firmware.a, flies a rigid body with linear
 * damping (a plant the controller is not told: it gets M only) from a 0.6 m / 17 degree offset
 * to a hold, and checks what a firmware relies on: the error falls, a bad call is refused with
 * its status and tau set to zero (neutral). Exit 0 when every check holds. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

enum { DSA_OK = 0, DSA_NULL = 1, DSA_INVALID = 2, DSA_NOT_INIT = 3, DSA_REFUSED = 4 };
int dsa_init(double h, double delay, const double *mass);
int dsa_step(const double *eta, const double *nu, const double *ref_now, const double *ref_next,
             double *tau);
int dsa_reset(void);
size_t dsa_arena_used(void);

/* The firmware's part of a panic: thrusters to neutral, then halt (here: exit non-zero). */
void dsa_on_panic(void) {
    fprintf(stderr, "panic: thrusters to neutral\n");
    exit(70);
}

/* Host only: the host's precompiled core library is built for unwinding and names the
 * personality routine, although nothing here unwinds (panic = "abort"). A bare-metal target's
 * core names none: firmware needs no such stub. */
void rust_eh_personality(void) { abort(); }

static const double M[6] = {19.86, 20.62, 32.18, 0.449, 0.365, 0.592};
static const double D[6] = {4.03, 6.22, 5.18, 0.07, 0.07, 0.07};

/* eta_dot = J(eta) nu (Fossen 2011, eq 2.53: zyx Euler angles). */
static void kinematics(const double *eta, const double *nu, double *eta_dot) {
    double cf = cos(eta[3]), sf = sin(eta[3]), ct = cos(eta[4]), st = sin(eta[4]);
    double cp = cos(eta[5]), sp = sin(eta[5]);
    double R[3][3] = {{cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st},
                      {sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf},
                      {-st, ct * sf, ct * cf}};
    for (int i = 0; i < 3; i++)
        eta_dot[i] = R[i][0] * nu[0] + R[i][1] * nu[1] + R[i][2] * nu[2];
    eta_dot[3] = nu[3] + sf * st / ct * nu[4] + cf * st / ct * nu[5];
    eta_dot[4] = cf * nu[4] - sf * nu[5];
    eta_dot[5] = sf / ct * nu[4] + cf / ct * nu[5];
}

/* One RK4 step of x = (eta, nu) under tau held: M nu_dot = tau - D nu. */
static void rk4(double *x, const double *tau, double dt) {
    double k[4][12], y[12];
    for (int s = 0; s < 4; s++) {
        double c = s == 0 ? 0.0 : (s == 3 ? 1.0 : 0.5);
        for (int i = 0; i < 12; i++) y[i] = x[i] + (s ? c * dt * k[s - 1][i] : 0.0);
        kinematics(y, y + 6, k[s]);
        for (int i = 0; i < 6; i++) k[s][6 + i] = (tau[i] - D[i] * y[6 + i]) / M[i];
    }
    for (int i = 0; i < 12; i++)
        x[i] += dt / 6.0 * (k[0][i] + 2 * k[1][i] + 2 * k[2][i] + k[3][i]);
}

static double pose_error(const double *x) {
    double s = 0;
    for (int i = 0; i < 6; i++) s += x[i] * x[i];
    return sqrt(s);
}

static int failures = 0;
static void check(int ok, const char *what) {
    printf("%s %s\n", ok ? "ok  " : "FAIL", what);
    if (!ok) failures++;
}

int main(void) {
    const double h = 0.1;
    double mass[36] = {0}, bad[36] = {0};
    for (int i = 0; i < 6; i++) mass[7 * i] = M[i], bad[7 * i] = i == 2 ? -1.0 : M[i];
    double x[12] = {0.4, -0.3, 0.3, 0.0, 0.0, 0.3}, ref[12] = {0}, tau[6] = {1, 1, 1, 1, 1, 1};

    check(dsa_step(x, x + 6, ref, ref, tau) == DSA_NOT_INIT && tau[0] == 0.0,
          "a step before dsa_init is refused, tau neutral");
    check(dsa_init(h, 0.0, NULL) == DSA_NULL, "dsa_init(NULL) is refused");
    check(dsa_init(h, 0.0, bad) == DSA_INVALID, "an M that is not positive definite is refused");
    check(dsa_init(-h, 0.0, mass) == DSA_INVALID, "a period h <= 0 is refused");
    check(dsa_init(0.0, 0.0, mass) == DSA_INVALID, "a period h = 0 is refused");
    check(dsa_init(NAN, 0.0, mass) == DSA_INVALID, "a NaN period is refused");
    check(dsa_init(h, -0.05, mass) == DSA_INVALID, "a negative declared delay is refused");
    check(dsa_init(h, NAN, mass) == DSA_INVALID, "a NaN declared delay is refused");
    check(dsa_init(h, 1e9, mass) == DSA_INVALID, "a huge declared delay is refused");
    check(dsa_init(h, 0.0, mass) == DSA_OK, "dsa_init with the vehicle's M");
    printf("     arena in use after dsa_init: %zu bytes\n", dsa_arena_used());

    const double e0 = pose_error(x);
    double e10 = 0, worst_late = 0;
    size_t arena = dsa_arena_used();
    for (int n = 0; n < 400; n++) {
        if (dsa_step(x, x + 6, ref, ref, tau) != DSA_OK) {
            check(0, "a step of the flight");
            break;
        }
        for (int k = 0; k < 10; k++) rk4(x, tau, h / 10);
        if (n == 99) e10 = pose_error(x);
        if (n >= 300 && pose_error(x) > worst_late) worst_late = pose_error(x);
    }
    printf("     ||eta~||: %.3g at 0 s, %.3g at 10 s, max %.3g over 30-40 s\n", e0, e10,
           worst_late);
    check(e10 < 0.05 * e0, "the pose error falls 20-fold within 10 s");
    check(worst_late < 1e-3, "and stays below 1 mm / 1 mrad over 30-40 s");
    check(dsa_arena_used() == arena, "400 steps allocate nothing");

    double nan_eta[6] = {NAN, 0, 0, 0, 0, 0};
    tau[0] = 1.0;
    check(dsa_step(nan_eta, x + 6, ref, ref, tau) == DSA_REFUSED && tau[0] == 0.0,
          "a NaN measurement is refused, tau neutral");
    check(dsa_step(x, x + 6, NULL, ref, tau) == DSA_NULL, "a null reference is refused");
    check(dsa_reset() == DSA_OK, "dsa_reset after a gap");
    check(dsa_step(x, x + 6, ref, ref, tau) == DSA_OK, "and the next step flies");
    printf("%s\n", failures ? "FAILED" : "all checks hold");
    return failures ? 1 : 0;
}
