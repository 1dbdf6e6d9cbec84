/* swarm-fmu native steps: the doStep of SatelliteDynamics and of AttitudeReference in C.
 *
 * Compiled into the native loader (swarm_fmu_loader.c, "The native step"). Each function is a
 * transcription, operation for operation and in the same order, of the Python the slave runs
 * otherwise:
 *   swarm_fmu_native_dynamics  SatelliteDynamics.step: core/actuator.py applied(), the constant
 *                              disturbance added, core/rigid_body.py propagate() (derivatives,
 *                              rk4_step, switch_to_shadow), finite(), then _publish();
 *   swarm_fmu_native_reference AttitudeReference.step: core/reference.py propagate() (with
 *                              core/mrp.py G_times and ReferenceMotion.omega), then _publish(t + h).
 * The loader is compiled with -ffp-contract=off (no fused multiply-add) and without -ffast-math,
 * so every operation is one IEEE double operation as in CPython (and in the compiled core, built
 * with the same contract); cos and sin are libm's, which Python's math module calls too. A test
 * requires the same floats, bit for bit, from this step and from the Python one
 * (tests/fmus/test_native_step.py), and the engine-equality tests compare the FMU engine with the
 * direct engine.
 *
 * The slave's buffers (fmus/swarm_fmu_fast.py): r, its Reals by value reference; x, the state the
 * step keeps that is not a Real variable (layout below, written by the slave); off, the value
 * references of the vectors the step reads and writes (layout below). A step returns 1 when it
 * completed and committed its results, 0 when the Python step must run instead (the state became
 * non-finite: the slave logs why and discards the step); on 0 nothing has been written.
 */
#include <math.h>
#include <stdint.h>

#include "swarm_fmu_native.h"

/* ---- MRP kinematics, SatelliteDynamics ------------------------------------------------------------ */

typedef struct {
    double j[9], i[9];                    /* J and its inverse, row-major */
} Body;

/* mrp.G_times: sigma_dot = G(sigma) w (rigid_body.derivatives has the same lines) */
static void G_times(const double s[3], const double w[3], double out[3])
{
    double s1 = s[0], s2 = s[1], s3 = s[2], w1 = w[0], w2 = w[1], w3 = w[2];
    double n2 = s1 * s1 + s2 * s2 + s3 * s3;
    double sw = s1 * w1 + s2 * w2 + s3 * w3;
    double c = 1.0 - n2;
    out[0] = 0.25 * (c * w1 + 2.0 * (s2 * w3 - s3 * w2) + 2.0 * s1 * sw);
    out[1] = 0.25 * (c * w2 + 2.0 * (s3 * w1 - s1 * w3) + 2.0 * s2 * sw);
    out[2] = 0.25 * (c * w3 + 2.0 * (s1 * w2 - s2 * w1) + 2.0 * s3 * sw);
}

/* rigid_body.derivatives */
static void derivatives(const Body *b, const double s[3], const double w[3], const double u[3],
                        double sd[3], double wd[3])
{
    const double *J = b->j, *I = b->i;
    double w1 = w[0], w2 = w[1], w3 = w[2];
    double h1 = J[0] * w1 + J[1] * w2 + J[2] * w3;
    double h2 = J[3] * w1 + J[4] * w2 + J[5] * w3;
    double h3 = J[6] * w1 + J[7] * w2 + J[8] * w3;
    double r1 = u[0] - (w2 * h3 - w3 * h2);
    double r2 = u[1] - (w3 * h1 - w1 * h3);
    double r3 = u[2] - (w1 * h2 - w2 * h1);
    G_times(s, w, sd);
    wd[0] = I[0] * r1 + I[1] * r2 + I[2] * r3;
    wd[1] = I[3] * r1 + I[4] * r2 + I[5] * r3;
    wd[2] = I[6] * r1 + I[7] * r2 + I[8] * r3;
}

/* rigid_body.rk4_step: s, w advanced by h in place (unswitched) */
static void rk4_step(const Body *b, double s[3], double w[3], const double u[3], double h)
{
    double hh = 0.5 * h, a[3], bb[3], c[3], d[3], e[3], g[3], p[3], q[3], ts[3], tw[3];
    derivatives(b, s, w, u, a, bb);
    for (int k = 0; k < 3; k++) {
        ts[k] = s[k] + hh * a[k];
        tw[k] = w[k] + hh * bb[k];
    }
    derivatives(b, ts, tw, u, c, d);
    for (int k = 0; k < 3; k++) {
        ts[k] = s[k] + hh * c[k];
        tw[k] = w[k] + hh * d[k];
    }
    derivatives(b, ts, tw, u, e, g);
    for (int k = 0; k < 3; k++) {
        ts[k] = s[k] + h * e[k];
        tw[k] = w[k] + h * g[k];
    }
    derivatives(b, ts, tw, u, p, q);
    double h6 = h / 6.0;
    for (int k = 0; k < 3; k++) {
        s[k] = s[k] + h6 * (a[k] + 2.0 * (c[k] + e[k]) + p[k]);
        w[k] = w[k] + h6 * (bb[k] + 2.0 * (d[k] + g[k]) + q[k]);
    }
}

/* rigid_body.switch_to_shadow: 1 if s was switched to -s/|s|^2 */
static int switch_to_shadow(double s[3])
{
    double n2 = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
    if (n2 > 1.0) {
        s[0] = -s[0] / n2;
        s[1] = -s[1] / n2;
        s[2] = -s[2] / n2;
        return 1;
    }
    return 0;
}

/* actuator.applied: the torque over a step starting at t */
static void applied(const double *r, const uint32_t *off, double t, double a[3])
{
    const double *u = r + off[DYN_U], *stuck = r + off[DYN_STUCK], *bias = r + off[DYN_BIAS];
    for (int k = 0; k < 3; k++)
        if (t >= r[off[DYN_FAIL]])
            a[k] = stuck[k];
        else if (bias[0] != 0.0 || bias[1] != 0.0 || bias[2] != 0.0)
            a[k] = u[k] + bias[k];
        else
            a[k] = u[k];
}

int swarm_fmu_native_dynamics(double *r, double *x, const uint32_t *off, uint32_t *stale, double t, double h)
{
    Body b;
    double a[3], torque[3], s[3], w[3];
    const double *dist = r + off[DYN_DIST];
    for (int k = 0; k < 9; k++) {
        b.j[k] = r[off[DYN_J] + k];
        b.i[k] = x[DYN_X_JINV + k];
    }
    applied(r, off, t, a);
    for (int k = 0; k < 3; k++) {
        torque[k] = a[k] + dist[k];
        s[k] = r[off[DYN_SIGMA] + k];
        w[k] = r[off[DYN_OMEGA] + k];
    }
    long substeps = (long)x[DYN_X_SUBSTEPS], switches = 0;
    double dt = h / (double)substeps;
    for (long n = 0; n < substeps; n++) {
        rk4_step(&b, s, w, torque, dt);
        switches += switch_to_shadow(s);
    }
    if (!isfinite(s[0] + s[1] + s[2] + w[0] + w[1] + w[2]))
        return 0;
    for (int k = 0; k < 3; k++) {
        r[off[DYN_SIGMA] + k] = s[k];
        r[off[DYN_OMEGA] + k] = w[k];
    }
    x[DYN_X_SWITCHES] += (double)switches;
    x[DYN_X_T_NEXT] = t + h;
    applied(r, off, t + h, a);
    for (int k = 0; k < 3; k++)
        r[off[DYN_APPLIED] + k] = a[k];
    *stale = 0;                           /* _publish_applied: torque_applied_B is current */
    return 1;
}

/* ---- AttitudeReference -------------------------------------------------------------------------- */
/* ReferenceMotion.omega */
static void omega_d(const double *r, const uint32_t *off, double t, double w[3])
{
    const double *A = r + off[REF_AMP], *P = r + off[REF_PERIOD], *F = r + off[REF_PHASE];
    for (int k = 0; k < 3; k++)
        w[k] = A[k] * cos(t / P[k] + F[k]);
}

int swarm_fmu_native_reference(double *r, double *x, const uint32_t *off, uint32_t *stale, double t, double h)
{
    (void)stale;                          /* the reference has no lazy outputs */
    long substeps = (long)x[REF_X_SUBSTEPS];
    double dt = h / (double)substeps, hh = 0.5 * dt, h6 = dt / 6.0;
    double s[3], w[3], wm[3], a[3], b[3], c[3], d[3], ts[3];
    for (int k = 0; k < 3; k++)
        s[k] = r[off[REF_SIGMA] + k];
    for (long n = 0; n < substeps; n++) {
        double t0 = t + (double)n * dt;
        omega_d(r, off, t0, w);
        G_times(s, w, a);
        omega_d(r, off, t0 + 0.5 * dt, wm);
        for (int k = 0; k < 3; k++)
            ts[k] = s[k] + hh * a[k];
        G_times(ts, wm, b);
        for (int k = 0; k < 3; k++)
            ts[k] = s[k] + hh * b[k];
        G_times(ts, wm, c);
        omega_d(r, off, t0 + dt, w);
        for (int k = 0; k < 3; k++)
            ts[k] = s[k] + dt * c[k];
        G_times(ts, w, d);
        for (int k = 0; k < 3; k++)
            s[k] = s[k] + h6 * (a[k] + 2.0 * (b[k] + c[k]) + d[k]);
        switch_to_shadow(s);
    }
    double te = t + h;
    const double *A = r + off[REF_AMP], *P = r + off[REF_PERIOD], *F = r + off[REF_PHASE];
    omega_d(r, off, te, w);
    for (int k = 0; k < 3; k++) {
        r[off[REF_SIGMA] + k] = s[k];
        r[off[REF_OMEGA] + k] = w[k];
        r[off[REF_OMEGA_DOT] + k] = -A[k] / P[k] * sin(te / P[k] + F[k]);
    }
    return 1;
}
