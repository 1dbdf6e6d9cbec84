/* swarm-fmu native steps (swarm_fmu_native.c): the layouts the slave and the loader share.
 * Keep in step with NATIVE_LAYOUTS in fmus/swarm_fmu_fast.py (a test compares them). */
#ifndef SWARM_FMU_NATIVE_H
#define SWARM_FMU_NATIVE_H
#include <stdint.h>

enum { NATIVE_NONE, NATIVE_DYNAMICS, NATIVE_REFERENCE, NATIVE_CONTROLLER, NATIVE_KINDS };

/* SatelliteDynamics: off[] holds the first value reference of each vector, x[] its own state */
enum { DYN_J, DYN_U, DYN_FAIL, DYN_STUCK, DYN_BIAS, DYN_DIST, DYN_SIGMA, DYN_OMEGA, DYN_APPLIED, DYN_OFFS };
enum { DYN_X_JINV = 0, DYN_X_T_NEXT = 9, DYN_X_SWITCHES, DYN_X_SUBSTEPS, DYN_XS };
/* AttitudeReference */
enum { REF_AMP, REF_PERIOD, REF_PHASE, REF_SIGMA, REF_OMEGA, REF_OMEGA_DOT, REF_OFFS };
enum { REF_X_SUBSTEPS, REF_XS };
/* AttitudeController: the 15 inputs sigma_BN .. omega_dot_RN_R, the 5 coord_*, the parameters,
 * the 10 stage-1 outputs s .. theta_err_deg, the 6 stage-2 outputs torque_cmd_B, torque_B */
enum { CTL_IN, CTL_COORD, CTL_J0, CTL_ALPHA, CTL_EPS, CTL_D0, CTL_UMAX, CTL_BL, CTL_OUT, CTL_UCMD, CTL_OFFS };
enum { CTL_X_LIN, CTL_X_TERM, CTL_X_LIMIT, CTL_X_Q, CTL_X_FF = 6, CTL_XS = 9 };
#define NATIVE_MAX_OFFS 10                /* the most value references a kind takes (CTL_OFFS) */

/* one step of the model from t to t + h on the slave's buffers: 1 done, 0 run the Python step */
typedef int (*native_step_fn)(double *r, double *x, const uint32_t *off, uint32_t *stale, double t, double h);
int swarm_fmu_native_dynamics(double *r, double *x, const uint32_t *off, uint32_t *stale, double t, double h);
int swarm_fmu_native_reference(double *r, double *x, const uint32_t *off, uint32_t *stale, double t, double h);
/* compute the stale stages among `bits` (stale bits) of a model's lazy outputs: 1 done, 0 let Python */
typedef int (*native_refresh_fn)(double *r, double *x, const uint32_t *off, uint32_t *stale, uint32_t bits);
int swarm_fmu_native_controller(double *r, double *x, const uint32_t *off, uint32_t *stale, uint32_t bits);
#endif
