/* NativeSatelliteDynamics: the SatelliteDynamics FMU (fmus/swarm_fmu_dynamics.py) in C, as an FMI 2.0
 * Co-Simulation FMU that a user could have built apart from this project.
 *
 * Same model, same variables (names, value references, causalities, units), same floating-point
 * operations in the same order as swarm_fmu.core.rigid_body, so a run with it is bit-identical to
 * one with the Python FMU:
 *
 *     J omega_dot = -omega x J omega + u_a + d,   sigma_dot = G(sigma) omega,
 *
 * u_a = torque_B (+ torque_bias_B if any bias is set), or actuator_stuck_B from the first step that
 * starts at or after actuator_fail_time; u_a + d held over the step; `substeps` classical RK4
 * substeps per communication step, each followed by the switch to the MRP shadow set when
 * |sigma| > 1; sigma0 is taken in its short set.
 *
 * The FMI 2.0 state machine is the strict one of fmus/swarm_fmu_slave.py: a call in a state where
 * FMI 2.0 does not allow it, an unknown value reference, one of another type, a set of an output,
 * of a parameter after exitInitializationMode, a non-finite Real parameter (actuator_fail_time may
 * be +inf), substeps outside [1, 10000], an inertia that is not a rigid body's: refused, no effect,
 * one message through the logger, fmi2Error, and the instance goes to the (sticky) Error state.
 * A step whose state becomes non-finite returns fmi2Discard (state StepFailed). The capabilities the
 * model description declares absent (FMU state, directional derivatives, input derivatives,
 * asynchronous steps) return fmi2Error and leave the state alone.
 *
 * Build (tests/runner/data/native_dynamics/build_native.py does it):
 *     cc -shared -fPIC -O2 -ffp-contract=off -I<fmpy>/c-code -DMODEL_GUID='"{...}"' native_dynamics.c -lm
 * -ffp-contract=off: no fused multiply-add, so every product and sum is rounded as in CPython.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef MODEL_GUID
#define MODEL_GUID "{native-dynamics-unversioned}"
#endif

#define MAGIC 0x53574d44u           /* "SWMD": a live instance */
#define MAX_SUBSTEPS 10000
#define RTOL 1e-12

enum {
    VR_J = 0, VR_SIGMA0 = 9, VR_OMEGA0 = 12, VR_DIST = 15, VR_SUBSTEPS = 18, VR_U = 19,
    VR_SIGMA = 22, VR_OMEGA = 25, VR_SWITCHES = 28, VR_FAIL = 29, VR_STUCK = 30, VR_BIAS = 33,
    VR_APPLIED = 36, N_VARS = 39
};

typedef enum { PARAMETER, INPUT, OUTPUT } Causality;
typedef enum { REAL, INTEGER } Kind;

typedef struct {
    const char *name;
    Kind kind;
    Causality causality;
} Var;

static const Var VARS[N_VARS] = {
    {"J[1]", REAL, PARAMETER}, {"J[2]", REAL, PARAMETER}, {"J[3]", REAL, PARAMETER},
    {"J[4]", REAL, PARAMETER}, {"J[5]", REAL, PARAMETER}, {"J[6]", REAL, PARAMETER},
    {"J[7]", REAL, PARAMETER}, {"J[8]", REAL, PARAMETER}, {"J[9]", REAL, PARAMETER},
    {"sigma0[1]", REAL, PARAMETER}, {"sigma0[2]", REAL, PARAMETER}, {"sigma0[3]", REAL, PARAMETER},
    {"omega0[1]", REAL, PARAMETER}, {"omega0[2]", REAL, PARAMETER}, {"omega0[3]", REAL, PARAMETER},
    {"disturbance_B[1]", REAL, PARAMETER}, {"disturbance_B[2]", REAL, PARAMETER},
    {"disturbance_B[3]", REAL, PARAMETER},
    {"substeps", INTEGER, PARAMETER},
    {"torque_B[1]", REAL, INPUT}, {"torque_B[2]", REAL, INPUT}, {"torque_B[3]", REAL, INPUT},
    {"sigma_BN[1]", REAL, OUTPUT}, {"sigma_BN[2]", REAL, OUTPUT}, {"sigma_BN[3]", REAL, OUTPUT},
    {"omega_BN_B[1]", REAL, OUTPUT}, {"omega_BN_B[2]", REAL, OUTPUT}, {"omega_BN_B[3]", REAL, OUTPUT},
    {"shadow_switches", INTEGER, OUTPUT},
    {"actuator_fail_time", REAL, PARAMETER},
    {"actuator_stuck_B[1]", REAL, PARAMETER}, {"actuator_stuck_B[2]", REAL, PARAMETER},
    {"actuator_stuck_B[3]", REAL, PARAMETER},
    {"torque_bias_B[1]", REAL, PARAMETER}, {"torque_bias_B[2]", REAL, PARAMETER},
    {"torque_bias_B[3]", REAL, PARAMETER},
    {"torque_applied_B[1]", REAL, OUTPUT}, {"torque_applied_B[2]", REAL, OUTPUT},
    {"torque_applied_B[3]", REAL, OUTPUT},
};

typedef enum { INSTANTIATED, INITIALIZATION_MODE, STEP_COMPLETE, STEP_FAILED, TERMINATED, ERROR } State;
static const char *STATE_NAMES[] = {"Instantiated", "InitializationMode", "StepComplete", "StepFailed",
                                    "Terminated", "Error"};
#define IN(s, mask) (((mask) >> (s)) & 1u)
#define BIT(s) (1u << (s))
static const unsigned SET_STATES = BIT(INSTANTIATED) | BIT(INITIALIZATION_MODE) | BIT(STEP_COMPLETE);
static const unsigned GET_STATES = BIT(INITIALIZATION_MODE) | BIT(STEP_COMPLETE) | BIT(STEP_FAILED) |
                                   BIT(TERMINATED) | BIT(ERROR);
static const char *SET_WHERE = "Instantiated, InitializationMode or StepComplete";
static const char *GET_WHERE = "InitializationMode, StepComplete, StepFailed, Terminated or Error";

typedef struct {
    unsigned magic;
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging_on;
    State state;
    char why[512];                   /* the refusal that moved the instance to Error */
    double r[N_VARS];                /* Real values by value reference (other types unused) */
    int substeps;
    int switches;
    double J[3][3], Jinv[3][3];
    double sigma[3], omega[3];
    double t_next;                   /* start of the next step: setupExperiment, then t + h */
    int biased;
} Instance;

/* ---- logging and refusals ----------------------------------------------------------------- */
/* The message is passed as the format, its '%' doubled: a host that formats it (printf-like, as FMI
 * 2.0 has it) and one that does not (a ctypes callback, as fmpy's) both show the text. */
static void say(Instance *c, fmi2Status status, const char *category, const char *msg) {
    char esc[2048];
    size_t i = 0;
    if (c->logger == NULL)
        return;
    for (; *msg && i + 2 < sizeof esc; msg++) {
        if (*msg == '%')
            esc[i++] = '%';
        esc[i++] = *msg;
    }
    esc[i] = '\0';
    c->logger(c->env, c->name, status, category, esc);
}

static void enter(Instance *c, State s) { c->state = s; }

/* Log "<instance>: <function>: <what>"; fmi2Error moves to the Error state. Returns status. */
static fmi2Status refuse(Instance *c, const char *function, fmi2Status status, const char *what) {
    char msg[1024];
    snprintf(msg, sizeof msg, "%s: %s: %s", c->name, function, what);
    say(c, status, status == fmi2Discard ? "logStatusDiscard" : "logStatusError", msg);
    if (status == fmi2Error && c->state != ERROR) {
        snprintf(c->why, sizeof c->why, "%s: %s", function, what);
        enter(c, ERROR);
    }
    return status;
}

static fmi2Status refuse_state(Instance *c, const char *function, const char *where, const char *detail) {
    char what[1024], since[600] = "";
    if (c->state == ERROR && c->why[0])
        snprintf(since, sizeof since, " (since %s)", c->why);
    snprintf(what, sizeof what, "%snot allowed in state %s%s: FMI 2.0 allows it only in %s", detail,
             STATE_NAMES[c->state], since, where);
    return refuse(c, function, fmi2Error, what);
}

/* A capability the model description declares absent: fmi2Error, the state unchanged. */
static fmi2Status unsupported(fmi2Component comp, const char *function, const char *why) {
    Instance *c = (Instance *)comp;
    char msg[512];
    if (c == NULL || c->magic != MAGIC)
        return fmi2Error;
    snprintf(msg, sizeof msg, "%s: %s: not supported (%s)", c->name, function, why);
    say(c, fmi2Error, "logStatusError", msg);
    return fmi2Error;
}

static Instance *live(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    return c != NULL && c->magic == MAGIC ? c : NULL;
}

static void names(const fmi2ValueReference vr[], size_t nvr, char *out, size_t size) {
    size_t k, used = 0;
    out[0] = '\0';
    for (k = 0; k < nvr && k < 3; k++) {
        char one[64];
        if (vr[k] < N_VARS)
            snprintf(one, sizeof one, "%s%s", k ? ", " : "", VARS[vr[k]].name);
        else
            snprintf(one, sizeof one, "%svalue reference %u", k ? ", " : "", (unsigned)vr[k]);
        used += (size_t)snprintf(out + used, size > used ? size - used : 0, "%s", one);
    }
    if (nvr > 3 && used < size)
        snprintf(out + used, size - used, " and %zu more", nvr - 3);
    if (used < size && nvr)
        strncat(out, ": ", size - strlen(out) - 1);
}

/* "no such variable" / "is an Integer, not a Real"; NULL if vr is a variable of kind. */
static const char *wrong_kind(fmi2ValueReference vr, Kind kind, char *buf, size_t size) {
    static const char *KIND[] = {"a Real", "an Integer"};
    if (vr >= N_VARS) {
        snprintf(buf, size, "value reference %u: no such variable (this FMU has 0..%d)", (unsigned)vr, N_VARS - 1);
        return buf;
    }
    if (VARS[vr].kind != kind) {
        snprintf(buf, size, "%s (value reference %u) is %s, not %s", VARS[vr].name, (unsigned)vr,
                 KIND[VARS[vr].kind], KIND[kind]);
        return buf;
    }
    return NULL;
}

/* ---- the model: swarm_fmu.core.rigid_body and mrp, operation for operation ------------------ */
static void derivatives(const Instance *c, const double s[3], const double w[3], const double torque[3],
                        double sd[3], double wd[3]) {
    const double (*J)[3] = c->J, (*I)[3] = c->Jinv;
    double s1 = s[0], s2 = s[1], s3 = s[2], w1 = w[0], w2 = w[1], w3 = w[2];
    double h1 = J[0][0] * w1 + J[0][1] * w2 + J[0][2] * w3;
    double h2 = J[1][0] * w1 + J[1][1] * w2 + J[1][2] * w3;
    double h3 = J[2][0] * w1 + J[2][1] * w2 + J[2][2] * w3;
    double r1 = torque[0] - (w2 * h3 - w3 * h2);
    double r2 = torque[1] - (w3 * h1 - w1 * h3);
    double r3 = torque[2] - (w1 * h2 - w2 * h1);
    double n2 = s1 * s1 + s2 * s2 + s3 * s3;
    double sw = s1 * w1 + s2 * w2 + s3 * w3;
    double cc = 1.0 - n2;
    sd[0] = 0.25 * (cc * w1 + 2.0 * (s2 * w3 - s3 * w2) + 2.0 * s1 * sw);
    sd[1] = 0.25 * (cc * w2 + 2.0 * (s3 * w1 - s1 * w3) + 2.0 * s2 * sw);
    sd[2] = 0.25 * (cc * w3 + 2.0 * (s1 * w2 - s2 * w1) + 2.0 * s3 * sw);
    wd[0] = I[0][0] * r1 + I[0][1] * r2 + I[0][2] * r3;
    wd[1] = I[1][0] * r1 + I[1][1] * r2 + I[1][2] * r3;
    wd[2] = I[2][0] * r1 + I[2][1] * r2 + I[2][2] * r3;
}

static void rk4_step(const Instance *c, double s[3], double w[3], const double torque[3], double h) {
    double hh = 0.5 * h, h6;
    double a[3], b[3], cs[3], d[3], e[3], g[3], p[3], q[3], ts[3], tw[3];
    int k;
    derivatives(c, s, w, torque, a, b);
    for (k = 0; k < 3; k++) { ts[k] = s[k] + hh * a[k]; tw[k] = w[k] + hh * b[k]; }
    derivatives(c, ts, tw, torque, cs, d);
    for (k = 0; k < 3; k++) { ts[k] = s[k] + hh * cs[k]; tw[k] = w[k] + hh * d[k]; }
    derivatives(c, ts, tw, torque, e, g);
    for (k = 0; k < 3; k++) { ts[k] = s[k] + h * e[k]; tw[k] = w[k] + h * g[k]; }
    derivatives(c, ts, tw, torque, p, q);
    h6 = h / 6.0;
    for (k = 0; k < 3; k++) {
        s[k] = s[k] + h6 * (a[k] + 2.0 * (cs[k] + e[k]) + p[k]);
        w[k] = w[k] + h6 * (b[k] + 2.0 * (d[k] + g[k]) + q[k]);
    }
}

/* The shadow set -sigma/|sigma|^2 when |sigma| > 1; returns 1 if it switched. */
static int switch_to_shadow(double s[3]) {
    double n2 = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
    if (n2 > 1.0) {
        s[0] = -s[0] / n2; s[1] = -s[1] / n2; s[2] = -s[2] / n2;
        return 1;
    }
    return 0;
}

static void inverse(const double m[3][3], double out[3][3]) {
    double a = m[0][0], b = m[0][1], cc = m[0][2], e = m[1][0], f = m[1][1], g = m[1][2];
    double h = m[2][0], i = m[2][1], j = m[2][2];
    double d = (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]));
    out[0][0] = (f * j - g * i) / d; out[0][1] = (cc * i - b * j) / d; out[0][2] = (b * g - cc * f) / d;
    out[1][0] = (g * h - e * j) / d; out[1][1] = (a * j - cc * h) / d; out[1][2] = (cc * e - a * g) / d;
    out[2][0] = (e * i - f * h) / d; out[2][1] = (b * h - a * i) / d; out[2][2] = (a * f - b * e) / d;
}

static double det3(const double m[3][3]) {
    return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]));
}

static void sort3(double v[3]) {
    int i, j;
    for (i = 0; i < 2; i++)
        for (j = 0; j < 2 - i; j++)
            if (v[j] > v[j + 1]) { double t = v[j]; v[j] = v[j + 1]; v[j + 1] = t; }
}

/* Eigenvalues of a symmetric 3x3 matrix, ascending (swarm_fmu.core.linalg3.sym_eigvals). */
static void sym_eigvals(const double m[3][3], double lam[3]) {
    const double PI = 3.14159265358979323846;
    double p1 = m[0][1] * m[0][1] + m[0][2] * m[0][2] + m[1][2] * m[1][2];
    double q = (m[0][0] + m[1][1] + m[2][2]) / 3.0, p2, p, bm[3][3], r, phi;
    int i, j;
    if (p1 == 0.0) {
        lam[0] = m[0][0]; lam[1] = m[1][1]; lam[2] = m[2][2];
        sort3(lam);
        return;
    }
    p2 = (m[0][0] - q) * (m[0][0] - q) + (m[1][1] - q) * (m[1][1] - q) + (m[2][2] - q) * (m[2][2] - q) + 2.0 * p1;
    p = sqrt(p2 / 6.0);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++)
            bm[i][j] = (m[i][j] - (i == j ? q : 0.0)) / p;
    r = det3(bm) / 2.0;
    r = r < -1.0 ? -1.0 : r > 1.0 ? 1.0 : r;
    phi = acos(r) / 3.0;
    lam[0] = q + 2.0 * p * cos(phi);
    lam[2] = q + 2.0 * p * cos(phi + 2.0 * PI / 3.0);
    lam[1] = 3.0 * q - lam[0] - lam[2];
    sort3(lam);
}

static void load_J(Instance *c, double J[3][3]) {
    int i, j;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++)
            J[i][j] = c->r[VR_J + 3 * i + j];
}

/* Every parameter problem, "; "-separated, into out; returns their number. */
static int problems(Instance *c, char *out, size_t size) {
    int n = 0, k, i, j;
    size_t used = 0;
    double J[3][3], scale = 0.0, lam[3];
    static const int PAIRS[3][2] = {{0, 1}, {0, 2}, {1, 2}};
    out[0] = '\0';
#define ADD(...) do { if (used < size) used += (size_t)snprintf(out + used, size - used, "%s", n++ ? "; " : ""); \
                      if (used < size) used += (size_t)snprintf(out + used, size - used, __VA_ARGS__); } while (0)
    for (k = 0; k < N_VARS; k++) {
        if (VARS[k].causality != PARAMETER || VARS[k].kind != REAL)
            continue;
        if (!isfinite(c->r[k]) && !(k == VR_FAIL && c->r[k] == INFINITY))
            ADD("%s: must be finite%s, got %g", VARS[k].name, k == VR_FAIL ? " or +inf" : "", c->r[k]);
    }
    if (c->substeps < 1 || c->substeps > MAX_SUBSTEPS)
        ADD("substeps: must be in [1, %d], got %d", MAX_SUBSTEPS, c->substeps);
    load_J(c, J);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++)
            if (fabs(J[i][j]) > scale || isnan(J[i][j]))
                scale = fabs(J[i][j]);
    if (!isfinite(scale))
        return n;                        /* already reported */
    if (scale == 0.0)
        scale = 1.0;
    {
        int asym = 0;
        for (k = 0; k < 3; k++) {
            i = PAIRS[k][0]; j = PAIRS[k][1];
            if (fabs(J[i][j] - J[j][i]) > RTOL * scale) {
                ADD("J: not symmetric: J[%d][%d] = %.17g but J[%d][%d] = %.17g", i + 1, j + 1, J[i][j], j + 1,
                    i + 1, J[j][i]);
                asym = 1;
            }
        }
        if (asym)
            return n;
    }
    sym_eigvals(J, lam);
    if (lam[0] <= 0.0)
        ADD("J: not positive definite: principal moments %.6g, %.6g, %.6g", lam[0], lam[1], lam[2]);
    else if (lam[2] > lam[0] + lam[1] * (1.0 + RTOL))
        ADD("J: principal moments %.6g, %.6g, %.6g violate the triangle inequality (%.6g > %.6g + %.6g)",
            lam[0], lam[1], lam[2], lam[2], lam[0], lam[1]);
#undef ADD
    return n;
}

/* The torque the actuators apply over a step starting at t. */
static void applied(const Instance *c, double t, double out[3]) {
    const double *r = c->r;
    int k;
    for (k = 0; k < 3; k++) {
        if (t >= r[VR_FAIL])
            out[k] = r[VR_STUCK + k];
        else if (c->biased)
            out[k] = r[VR_U + k] + r[VR_BIAS + k];
        else
            out[k] = r[VR_U + k];
    }
}

static void publish(Instance *c) {
    int k;
    for (k = 0; k < 3; k++) {
        c->r[VR_SIGMA + k] = c->sigma[k];
        c->r[VR_OMEGA + k] = c->omega[k];
    }
    applied(c, c->t_next, c->r + VR_APPLIED);
}

static void initialize(Instance *c) {
    double n2;
    int k;
    load_J(c, c->J);
    inverse(c->J, c->Jinv);
    for (k = 0; k < 3; k++) {
        c->sigma[k] = c->r[VR_SIGMA0 + k];
        c->omega[k] = c->r[VR_OMEGA0 + k];
    }
    n2 = c->sigma[0] * c->sigma[0] + c->sigma[1] * c->sigma[1] + c->sigma[2] * c->sigma[2];
    if (n2 > 1.0)                        /* mrp.short */
        for (k = 0; k < 3; k++)
            c->sigma[k] = -c->sigma[k] / n2;
    c->switches = 0;
    c->biased = c->r[VR_BIAS] != 0.0 || c->r[VR_BIAS + 1] != 0.0 || c->r[VR_BIAS + 2] != 0.0;
    publish(c);
}

static void start_values(Instance *c) {
    int k;
    for (k = 0; k < N_VARS; k++)
        c->r[k] = 0.0;
    c->r[VR_J] = c->r[VR_J + 4] = c->r[VR_J + 8] = 1.0;
    c->r[VR_FAIL] = 1e300;
    c->substeps = 1;
    c->switches = 0;
    c->t_next = 0.0;
    c->biased = 0;
    for (k = 0; k < 3; k++)
        c->sigma[k] = c->omega[k] = 0.0;
    c->why[0] = '\0';
    enter(c, INSTANTIATED);
}

/* In Initialization Mode the outputs follow the parameters and inputs set so far. */
static void preview(Instance *c) {
    char buf[2048];
    if (c->state == INITIALIZATION_MODE && problems(c, buf, sizeof buf) == 0)
        initialize(c);
}

/* ---- FMI 2.0: common functions ------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    static const char *KNOWN[] = {"logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal",
                                  "logAll"};
    Instance *c = live(comp);
    size_t k;
    if (c == NULL)
        return fmi2Error;
    if (nCategories > 0 && categories == NULL)
        return refuse(c, "fmi2SetDebugLogging", fmi2Error, "categories: NULL with nCategories > 0");
    for (k = 0; k < nCategories; k++) {
        int ok = 0;
        size_t i;
        for (i = 0; categories[k] != NULL && i < sizeof KNOWN / sizeof *KNOWN; i++)
            ok |= strcmp(categories[k], KNOWN[i]) == 0;
        if (!ok) {
            char what[300];
            snprintf(what, sizeof what, "categories: %.200s is not a log category of this FMU",
                     categories[k] ? categories[k] : "NULL");
            return refuse(c, "fmi2SetDebugLogging", fmi2Error, what);
        }
    }
    c->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance tmp, *c;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || instanceName == NULL)
        return NULL;
    memset(&tmp, 0, sizeof tmp);
    tmp.name = (char *)instanceName;
    tmp.logger = functions->logger;
    tmp.env = functions->componentEnvironment;
    if (fmuType != fmi2CoSimulation) {
        refuse(&tmp, "fmi2Instantiate", fmi2Error, "fmuType: this FMU supports Co-Simulation only");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        char what[400];
        snprintf(what, sizeof what, "fmuGUID: %.100s is not this FMU's %s", fmuGUID ? fmuGUID : "NULL", MODEL_GUID);
        refuse(&tmp, "fmi2Instantiate", fmi2Error, what);
        return NULL;
    }
    c = (Instance *)calloc(1, sizeof *c);
    if (c == NULL)
        return NULL;
    c->name = (char *)malloc(strlen(instanceName) + 1);
    if (c->name == NULL) {
        free(c);
        return NULL;
    }
    strcpy(c->name, instanceName);
    c->logger = functions->logger;
    c->env = functions->componentEnvironment;
    c->logging_on = loggingOn != fmi2False;
    c->magic = MAGIC;
    start_values(c);
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = live(comp);
    if (c == NULL)
        return;
    c->magic = 0;
    free(c->name);
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *c = live(comp);
    char what[128];
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (c == NULL)
        return fmi2Error;
    if (c->state != INSTANTIATED)
        return refuse_state(c, "fmi2SetupExperiment", "Instantiated", "");
    if (!isfinite(startTime)) {
        snprintf(what, sizeof what, "startTime: must be finite, got %g", startTime);
        return refuse(c, "fmi2SetupExperiment", fmi2Error, what);
    }
    c->t_next = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    Instance *c = live(comp);
    if (c == NULL)
        return fmi2Error;
    if (c->state != INSTANTIATED)
        return refuse_state(c, "fmi2EnterInitializationMode", "Instantiated", "");
    enter(c, INITIALIZATION_MODE);
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    Instance *c = live(comp);
    char buf[2048], what[2100];
    if (c == NULL)
        return fmi2Error;
    if (c->state != INITIALIZATION_MODE)
        return refuse_state(c, "fmi2ExitInitializationMode", "InitializationMode", "");
    if (problems(c, buf, sizeof buf)) {
        snprintf(what, sizeof what, "invalid parameters: %s", buf);
        return refuse(c, "fmi2ExitInitializationMode", fmi2Error, what);
    }
    initialize(c);
    enter(c, STEP_COMPLETE);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    Instance *c = live(comp);
    if (c == NULL)
        return fmi2Error;
    if (c->state != STEP_COMPLETE && c->state != STEP_FAILED)
        return refuse_state(c, "fmi2Terminate", "StepComplete or StepFailed", "");
    enter(c, TERMINATED);
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    Instance *c = live(comp);
    if (c == NULL)
        return fmi2Error;
    start_values(c);
    return fmi2OK;
}

/* ---- getting and setting values ------------------------------------------------------------- */
/* Common checks of a get: state, array pointers, kinds. fmi2OK if the get may go ahead. */
static fmi2Status may_get(Instance *c, const char *function, const fmi2ValueReference vr[], size_t nvr,
                          const void *value, Kind kind) {
    char detail[300], buf[300];
    size_t k;
    if (!IN(c->state, GET_STATES)) {
        names(vr ? vr : NULL, vr ? nvr : 0, detail, sizeof detail);
        return refuse_state(c, function, GET_WHERE, detail);
    }
    if (nvr > 0 && (vr == NULL || value == NULL))
        return refuse(c, function, fmi2Error, "vr or value: NULL with nvr > 0");
    for (k = 0; k < nvr; k++)
        if (wrong_kind(vr[k], kind, buf, sizeof buf))
            return refuse(c, function, fmi2Error, buf);
    if (c->state == INITIALIZATION_MODE)
        preview(c);
    return fmi2OK;
}

/* Common checks of a set; every value checked before any is stored (a refused call has no effect). */
static fmi2Status may_set(Instance *c, const char *function, const fmi2ValueReference vr[], size_t nvr,
                          const void *value, Kind kind) {
    char detail[300], buf[400];
    size_t k;
    if (!IN(c->state, SET_STATES)) {
        names(vr ? vr : NULL, vr ? nvr : 0, detail, sizeof detail);
        return refuse_state(c, function, SET_WHERE, detail);
    }
    if (nvr > 0 && (vr == NULL || value == NULL))
        return refuse(c, function, fmi2Error, "vr or value: NULL with nvr > 0");
    for (k = 0; k < nvr; k++) {
        const Var *v;
        if (wrong_kind(vr[k], kind, buf, sizeof buf))
            return refuse(c, function, fmi2Error, buf);
        v = &VARS[vr[k]];
        if (v->causality == OUTPUT) {
            snprintf(buf, sizeof buf, "%s is an output: only inputs and parameters can be set", v->name);
            return refuse(c, function, fmi2Error, buf);
        }
        if (v->causality == PARAMETER) {
            if (c->state == STEP_COMPLETE) {
                snprintf(buf, sizeof buf, "%s is a fixed parameter: it can be set only before "
                                          "fmi2ExitInitializationMode", v->name);
                return refuse(c, function, fmi2Error, buf);
            }
            if (kind == REAL) {
                double x = ((const fmi2Real *)value)[k];
                if (!isfinite(x) && !(vr[k] == VR_FAIL && x == INFINITY)) {
                    snprintf(buf, sizeof buf, "%s: must be finite%s, got %g", v->name,
                             vr[k] == VR_FAIL ? " or +inf" : "", x);
                    return refuse(c, function, fmi2Error, buf);
                }
            } else {
                int x = ((const fmi2Integer *)value)[k];
                if (x < 1 || x > MAX_SUBSTEPS) {
                    snprintf(buf, sizeof buf, "%s: must be in [1, %d], got %d", v->name, MAX_SUBSTEPS, x);
                    return refuse(c, function, fmi2Error, buf);
                }
            }
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *c = live(comp);
    size_t k;
    if (c == NULL)
        return fmi2Error;
    if (may_get(c, "fmi2GetReal", vr, nvr, value, REAL) != fmi2OK) {
        for (k = 0; value != NULL && k < nvr; k++)
            value[k] = NAN;
        return fmi2Error;
    }
    for (k = 0; k < nvr; k++)
        value[k] = c->r[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *c = live(comp);
    size_t k;
    if (c == NULL)
        return fmi2Error;
    if (may_get(c, "fmi2GetInteger", vr, nvr, value, INTEGER) != fmi2OK) {
        for (k = 0; value != NULL && k < nvr; k++)
            value[k] = 0;
        return fmi2Error;
    }
    for (k = 0; k < nvr; k++)
        value[k] = vr[k] == VR_SUBSTEPS ? c->substeps : c->switches;
    return fmi2OK;
}

/* No Boolean or String variables: nvr == 0 is the only call that succeeds. */
static fmi2Status no_such(Instance *c, const char *function, const fmi2ValueReference vr[], size_t nvr,
                          int set, const char *kind) {
    char detail[300], buf[300];
    if (!IN(c->state, set ? SET_STATES : GET_STATES)) {
        names(vr ? vr : NULL, vr ? nvr : 0, detail, sizeof detail);
        return refuse_state(c, function, set ? SET_WHERE : GET_WHERE, detail);
    }
    if (nvr == 0)
        return fmi2OK;
    if (vr == NULL)
        return refuse(c, function, fmi2Error, "vr: NULL with nvr > 0");
    if (vr[0] >= N_VARS)
        snprintf(buf, sizeof buf, "value reference %u: no such variable (this FMU has 0..%d)", (unsigned)vr[0],
                 N_VARS - 1);
    else
        snprintf(buf, sizeof buf, "%s (value reference %u) is %s, not a %s", VARS[vr[0]].name, (unsigned)vr[0],
                 VARS[vr[0]].kind == REAL ? "a Real" : "an Integer", kind);
    return refuse(c, function, fmi2Error, buf);
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Instance *c = live(comp);
    (void)value;
    return c == NULL ? fmi2Error : no_such(c, "fmi2GetBoolean", vr, nvr, 0, "Boolean");
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    Instance *c = live(comp);
    (void)value;
    return c == NULL ? fmi2Error : no_such(c, "fmi2GetString", vr, nvr, 0, "String");
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *c = live(comp);
    size_t k;
    if (c == NULL)
        return fmi2Error;
    if (may_set(c, "fmi2SetReal", vr, nvr, value, REAL) != fmi2OK)
        return fmi2Error;
    for (k = 0; k < nvr; k++)
        c->r[vr[k]] = value[k];
    applied(c, c->t_next, c->r + VR_APPLIED);      /* torque_applied_B: direct feedthrough */
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    Instance *c = live(comp);
    size_t k;
    if (c == NULL)
        return fmi2Error;
    if (may_set(c, "fmi2SetInteger", vr, nvr, value, INTEGER) != fmi2OK)
        return fmi2Error;
    for (k = 0; k < nvr; k++)
        c->substeps = value[k];                     /* the only settable Integer */
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    Instance *c = live(comp);
    (void)value;
    return c == NULL ? fmi2Error : no_such(c, "fmi2SetBoolean", vr, nvr, 1, "Boolean");
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    Instance *c = live(comp);
    (void)value;
    return c == NULL ? fmi2Error : no_such(c, "fmi2SetString", vr, nvr, 1, "String");
}

/* ---- stepping ------------------------------------------------------------------------------ */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *c = live(comp);
    double t = currentCommunicationPoint, h = communicationStepSize, a[3], torque[3], dt;
    double s[3], w[3];
    char what[400];
    int k, n, sw = 0;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (c == NULL)
        return fmi2Error;
    if (c->state != STEP_COMPLETE)
        return refuse_state(c, "fmi2DoStep", "StepComplete", "");
    if (!(h > 0.0 && isfinite(h))) {
        snprintf(what, sizeof what, "communicationStepSize: must be finite and > 0, got %g", h);
        return refuse(c, "fmi2DoStep", fmi2Error, what);
    }
    if (!isfinite(t)) {
        snprintf(what, sizeof what, "currentCommunicationPoint: must be finite, got %g", t);
        return refuse(c, "fmi2DoStep", fmi2Error, what);
    }
    applied(c, t, a);
    for (k = 0; k < 3; k++) {
        torque[k] = a[k] + c->r[VR_DIST + k];
        s[k] = c->sigma[k];
        w[k] = c->omega[k];
    }
    dt = h / c->substeps;
    for (n = 0; n < c->substeps; n++) {
        rk4_step(c, s, w, torque, dt);
        sw += switch_to_shadow(s);
    }
    c->switches += sw;
    for (k = 0; k < 3; k++) {
        c->sigma[k] = s[k];
        c->omega[k] = w[k];
    }
    if (!isfinite(s[0] + s[1] + s[2] + w[0] + w[1] + w[2])) {
        snprintf(what, sizeof what, "sigma_BN, omega_BN_B: the state became non-finite in the step from t=%.17g s "
                 "(sigma=(%g, %g, %g), omega=(%g, %g, %g)); the motion diverged", t, s[0], s[1], s[2], w[0], w[1],
                 w[2]);
        refuse(c, "fmi2DoStep", fmi2Discard, what);
        enter(c, STEP_FAILED);
        return fmi2Discard;
    }
    c->t_next = t + h;
    publish(c);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return unsupported(c, "fmi2CancelStep", "doStep never returns fmi2Pending");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStatus", "doStep never returns fmi2Pending");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetRealStatus", "no status of this kind");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetIntegerStatus", "no status of this kind");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetBooleanStatus", "no status of this kind");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStringStatus", "no status of this kind");
}

/* ---- what the model description declares absent ---------------------------------------------- */
#define NO_STATE "canGetAndSetFMUstate is false"

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2GetFMUstate", NO_STATE);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2SetFMUstate", NO_STATE);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2FreeFMUstate", NO_STATE);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate; (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize", "canSerializeFMUstate is false");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    (void)FMUstate; (void)serializedState; (void)size;
    return unsupported(c, "fmi2SerializeFMUstate", "canSerializeFMUstate is false");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    (void)serializedState; (void)size; (void)FMUstate;
    return unsupported(c, "fmi2DeSerializeFMUstate", "canSerializeFMUstate is false");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs is false");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0");
}
