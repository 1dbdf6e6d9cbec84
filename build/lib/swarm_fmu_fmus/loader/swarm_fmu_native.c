/* swarm-fmu native steps: the doStep of SatelliteDynamics and of AttitudeReference in C.
 *
 * Compiled into the native loader (swarm_fmu_loader.c, "The native step"). Each function is a
 * transcription, operation for operation and in the same order, of the Python the slave runs
 * otherwise:
 *   swarm_fmu_native_dynamics  SatelliteDynamics.step: core/actuator.py applied(), the constant
 *                              disturbance added, core/rigid_body.py propagate() (derivatives,
 *                              rk4_step, switch_to_shadow), finite(), then _publish_applied();
 *   swarm_fmu_native_reference AttitudeReference.step: core/reference.py propagate() (with
 *                              core/mrp.py G_times and ReferenceMotion.omega), then _publish(t + h);
 *   swarm_fmu_native_controller AttitudeController._evaluate, the law's two stages (its refresh:
 *                              the controller has no state to step).
 * The loader is compiled with -ffp-contract=off (no fused multiply-add), -fno-builtin-pow (pow
 * stays libm's, as Python's float power; GCC would make pow(x, 2.0) x*x, which differs in the
 * last bit now and then) and without -ffast-math, so every operation is one IEEE double
 * operation as in CPython (and in the compiled core, built with the same contract); cos, sin,
 * atan and pow are libm's, which Python's math module and float power call too. A test
 * requires the same floats, bit for bit, from this step and from the Python one
 * (tests/fmus/test_native_step.py), and the engine-equality tests compare the FMU engine with the
 * direct engine.
 *
 * The slave's buffers (fmus/swarm_fmu_fast.py): r, its Reals by value reference; x, the state the
 * step keeps that is not a Real variable (layout below, written by the slave); off, the value
 * references of the vectors the step reads and writes (layout below). A step returns 1 when it
 * completed and committed its results, 0 when the Python step must run instead (the state became
 * non-finite: the slave logs why and discards the step); on 0 nothing has been written. The
 * controller's refresh likewise.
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

/* ---- AttitudeController ------------------------------------------------------------------------- */
/* The law's two stages (core/control.py tracking() and torque(), with core/mrp.py relative, dcm,
 * principal_angle, Gdot_times, Ginv_times and core/sliding.py sig_dsig), computed when a get
 * needs an output whose stage is stale, as the slave's refresh would. Inputs outside the domain
 * where the Python law is plain arithmetic (a value that is not finite or beyond 1e100, where a
 * power could overflow and Python raise; an attitude the error set cannot be formed from in two
 * tries) are left to Python: the refresh returns 0. */
#define CTL_TRACKING 1u
#define CTL_TORQUE 2u
#define CTL_BOUND 1e100

/* mrp.relative: sigma_BR of sigma_BN b and sigma_RN r, short set; 0 where Python would recurse twice */
static int relative(const double b[3], const double r_in[3], double x[3], int depth)
{
    double r1 = r_in[0], r2 = r_in[1], r3 = r_in[2], b1 = b[0], b2 = b[1], b3 = b[2];
    double nr = r1 * r1 + r2 * r2 + r3 * r3;
    double nb = b1 * b1 + b2 * b2 + b3 * b3;
    double den = 1.0 + nr * nb + 2.0 * (r1 * b1 + r2 * b2 + r3 * b3);
    if (fabs(den) < 1e-9) {
        if (depth > 0 || nr == 0.0)
            return 0;
        double sh[3] = {-r1 / nr, -r2 / nr, -r3 / nr};       /* mrp.shadow */
        return relative(b, sh, x, depth + 1);
    }
    double cr = 1.0 - nr, cb = 1.0 - nb;
    double x1 = (cr * b1 - cb * r1 + 2.0 * (b2 * r3 - b3 * r2)) / den;
    double x2 = (cr * b2 - cb * r2 + 2.0 * (b3 * r1 - b1 * r3)) / den;
    double x3 = (cr * b3 - cb * r3 + 2.0 * (b1 * r2 - b2 * r1)) / den;
    double n = x1 * x1 + x2 * x2 + x3 * x3;
    if (n > 1.0) {
        x[0] = -x1 / n;
        x[1] = -x2 / n;
        x[2] = -x3 / n;
    } else {
        x[0] = x1;
        x[1] = x2;
        x[2] = x3;
    }
    return 1;
}

/* mrp.dcm, row-major */
static void dcm(const double s[3], double m[9])
{
    double s1 = s[0], s2 = s[1], s3 = s[2];
    double n2 = s1 * s1 + s2 * s2 + s3 * s3;
    double d = pow(1.0 + n2, 2.0);
    double a = 4.0 * (1.0 - n2) / d;
    double b = 8.0 / d;
    m[0] = 1.0 + b * (s1 * s1 - n2); m[1] = b * s1 * s2 + a * s3;       m[2] = b * s1 * s3 - a * s2;
    m[3] = b * s2 * s1 - a * s3;       m[4] = 1.0 + b * (s2 * s2 - n2); m[5] = b * s2 * s3 + a * s1;
    m[6] = b * s3 * s1 + a * s2;       m[7] = b * s3 * s2 - a * s1;       m[8] = 1.0 + b * (s3 * s3 - n2);
}

/* sliding.sig_dsig */
static void sig_dsig(double x, double alpha, double eps, double *g, double *d)
{
    double ax = fabs(x);
    if (ax >= eps) {
        double p = pow(ax, alpha - 1.0);
        *g = p * x;
        *d = alpha * p;
        return;
    }
    double r1 = (2.0 - alpha) * pow(eps, alpha - 1.0);
    double r2 = (alpha - 1.0) * pow(eps, alpha - 2.0);
    *g = r1 * x + r2 * x * ax;
    *d = r1 + 2.0 * r2 * ax;
}

/* control.tracking: s, sigma_BR, omega_BR_B, theta_err_deg into r, Q and -R0 into x */
static int tracking(double *r, double *x, const uint32_t *off)
{
    const double *in = r + off[CTL_IN], *J = r + off[CTL_J0];
    const double *omega = in + 3, *omega_d = in + 9, *omega_dot_d = in + 12;
    double se[3], me[9], wd[3], wdd[3], we[3], sed[3], g[3], dg[3], s[3], gd[3];
    if (!relative(in, in + 6, se, 0))
        return 0;
    dcm(se, me);
    for (int k = 0; k < 3; k++) {
        wd[k] = me[3 * k] * omega_d[0] + me[3 * k + 1] * omega_d[1] + me[3 * k + 2] * omega_d[2];
        wdd[k] = me[3 * k] * omega_dot_d[0] + me[3 * k + 1] * omega_dot_d[1] + me[3 * k + 2] * omega_dot_d[2];
    }
    for (int k = 0; k < 3; k++)
        we[k] = omega[k] - wd[k];
    G_times(se, we, sed);
    double lin = x[CTL_X_LIN], term = x[CTL_X_TERM], al = r[off[CTL_ALPHA]], ep = r[off[CTL_EPS]];
    for (int k = 0; k < 3; k++)
        if (term != 0.0)
            sig_dsig(se[k], al, ep, &g[k], &dg[k]);
        else
            g[k] = dg[k] = 0.0;
    for (int k = 0; k < 3; k++)
        s[k] = sed[k] + lin * se[k] + term * g[k];
    /* mrp.Gdot_times(se, sed, we) */
    double ssd = se[0] * sed[0] + se[1] * sed[1] + se[2] * sed[2];
    double sw = se[0] * we[0] + se[1] * we[1] + se[2] * we[2];
    double dw = sed[0] * we[0] + sed[1] * we[1] + sed[2] * we[2];
    gd[0] = 0.5 * (-ssd * we[0] + (sed[1] * we[2] - sed[2] * we[1]) + sed[0] * sw + se[0] * dw);
    gd[1] = 0.5 * (-ssd * we[1] + (sed[2] * we[0] - sed[0] * we[2]) + sed[1] * sw + se[1] * dw);
    gd[2] = 0.5 * (-ssd * we[2] + (sed[0] * we[1] - sed[1] * we[0]) + sed[2] * sw + se[2] * dw);
    double w1 = omega[0], w2 = omega[1], w3 = omega[2];
    double h1 = J[0] * w1 + J[1] * w2 + J[2] * w3;
    double h2 = J[3] * w1 + J[4] * w2 + J[5] * w3;
    double h3 = J[6] * w1 + J[7] * w2 + J[8] * w3;
    double e1 = we[0], e2 = we[1], e3 = we[2], b1 = wd[0], b2 = wd[1], b3 = wd[2];
    double c1 = wdd[0] - (e2 * b3 - e3 * b2);
    double c2 = wdd[1] - (e3 * b1 - e1 * b3);
    double c3 = wdd[2] - (e1 * b2 - e2 * b1);
    double *q = x + CTL_X_Q, *ff = x + CTL_X_FF;
    for (int k = 0; k < 3; k++)
        q[k] = gd[k] + (lin + term * dg[k]) * sed[k];
    ff[0] = (w2 * h3 - w3 * h2) + J[0] * c1 + J[1] * c2 + J[2] * c3;
    ff[1] = (w3 * h1 - w1 * h3) + J[3] * c1 + J[4] * c2 + J[5] * c3;
    ff[2] = (w1 * h2 - w2 * h1) + J[6] * c1 + J[7] * c2 + J[8] * c3;
    /* mrp.principal_angle, then math.degrees (x * (180 / pi)) */
    double n = sqrt(se[0] * se[0] + se[1] * se[1] + se[2] * se[2]);
    if (n > 1.0)
        n = 1.0 / n;
    double *out = r + off[CTL_OUT];
    for (int k = 0; k < 3; k++) {
        out[k] = s[k];
        out[3 + k] = se[k];
        out[6 + k] = we[k];
    }
    out[9] = 4.0 * atan(n) * (180.0 / M_PI);
    return 1;
}

/* control._switch */
static double switch_(double x, double width)
{
    if (width > 0.0) {
        double y = x / width;
        return y > 1.0 ? 1.0 : (y < -1.0 ? -1.0 : y);
    }
    return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0);
}

/* control.torque: torque_cmd_B, torque_B into r, from stage 1 (r, x) and the coordination inputs */
static void torque(double *r, const double *x, const uint32_t *off)
{
    const double *out = r + off[CTL_OUT], *s = out, *se = out + 3, *q = x + CTL_X_Q, *ff = x + CTL_X_FF;
    const double *co = r + off[CTL_COORD], *J = r + off[CTL_J0];
    double K = co[0], Phi = co[4], g = r[off[CTL_D0]] + Phi, bl = r[off[CTL_BL]], v[3], xv[3], u[3];
    for (int k = 0; k < 3; k++)
        v[k] = q[k] + g * switch_(s[k], bl) + K * s[k] - co[1 + k];
    /* mrp.Ginv_times(se, v) */
    double s1 = se[0], s2 = se[1], s3 = se[2], v1 = v[0], v2 = v[1], v3 = v[2];
    double n2 = s1 * s1 + s2 * s2 + s3 * s3;
    double sv = s1 * v1 + s2 * v2 + s3 * v3;
    double c = 1.0 - n2;
    double kk = 4.0 / ((1.0 + n2) * (1.0 + n2));
    xv[0] = kk * (c * v1 - 2.0 * (s2 * v3 - s3 * v2) + 2.0 * s1 * sv);
    xv[1] = kk * (c * v2 - 2.0 * (s3 * v1 - s1 * v3) + 2.0 * s2 * sv);
    xv[2] = kk * (c * v3 - 2.0 * (s1 * v2 - s2 * v1) + 2.0 * s3 * sv);
    double *cmd = r + off[CTL_UCMD];
    for (int k = 0; k < 3; k++)
        u[k] = ff[k] - (J[3 * k] * xv[0] + J[3 * k + 1] * xv[1] + J[3 * k + 2] * xv[2]);
    double um = r[off[CTL_UMAX]];
    for (int k = 0; k < 3; k++) {
        cmd[k] = u[k];
        cmd[3 + k] = x[CTL_X_LIMIT] == 0.0 ? u[k] : (u[k] > um ? um : (u[k] < -um ? -um : u[k]));
    }
}

int swarm_fmu_native_controller(double *r, double *x, const uint32_t *off, uint32_t *stale, uint32_t bits)
{
    const double *in = r + off[CTL_IN], *co = r + off[CTL_COORD];
    for (int k = 0; k < 15; k++)
        if (!(fabs(in[k]) <= CTL_BOUND))
            return 0;
    if ((*stale & CTL_TRACKING) && !tracking(r, x, off))
        return 0;
    *stale &= ~CTL_TRACKING;
    if ((bits & CTL_TORQUE) && (*stale & CTL_TORQUE)) {
        for (int k = 0; k < 5; k++)
            if (!(fabs(co[k]) <= CTL_BOUND))
                return 0;
        torque(r, x, off);
        *stale &= ~CTL_TORQUE;
    }
    return 1;
}
