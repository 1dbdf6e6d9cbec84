/* swarm-fmu native steps (swarm_fmu_native.c): the layouts the slave and the loader share.
 * Keep in step with NATIVE_LAYOUTS in fmus/swarm_fmu_fast.py (a test compares them). */
#ifndef SWARM_FMU_NATIVE_H
#define SWARM_FMU_NATIVE_H
#include <stdint.h>

enum { NATIVE_NONE, NATIVE_DYNAMICS, NATIVE_REFERENCE, NATIVE_KINDS };

/* SatelliteDynamics: off[] holds the first value reference of each vector, x[] its own state */
enum { DYN_J, DYN_U, DYN_FAIL, DYN_STUCK, DYN_BIAS, DYN_DIST, DYN_SIGMA, DYN_OMEGA, DYN_APPLIED, DYN_OFFS };
enum { DYN_X_JINV = 0, DYN_X_T_NEXT = 9, DYN_X_SWITCHES, DYN_X_SUBSTEPS, DYN_XS };
/* AttitudeReference */
enum { REF_AMP, REF_PERIOD, REF_PHASE, REF_SIGMA, REF_OMEGA, REF_OMEGA_DOT, REF_OFFS };
enum { REF_X_SUBSTEPS, REF_XS };

/* one step of the model from t to t + h on the slave's buffers: 1 done, 0 run the Python step */
typedef int (*native_step_fn)(double *r, double *x, const uint32_t *off, uint32_t *stale, double t, double h);
int swarm_fmu_native_dynamics(double *r, double *x, const uint32_t *off, uint32_t *stale, double t, double h);
int swarm_fmu_native_reference(double *r, double *x, const uint32_t *off, uint32_t *stale, double t, double h);
#endif
