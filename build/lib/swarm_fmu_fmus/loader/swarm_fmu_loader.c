/* swarm-fmu native loader: binaries/linux64/<model>.so of every swarm-fmu FMU.
 *
 * pythonfmu's binary (shipped in the FMU as binaries/linux64/<model>_pythonfmu.so) leaves the
 * Python C-API undefined: it only loads in a process that already has libpython loaded globally
 * (a Python host, or LD_PRELOAD). This loader sits in front of it so a host that is not Python
 * (a C/C++ master, the ecos CLI, proxyfmu, FMU checkers) can use the FMU with a plain environment.
 *
 * On the first fmi2Instantiate, once per process:
 *   1. If the process already runs a Python (Py_IsInitialized found with dlsym(RTLD_DEFAULT)), use
 *      it; it must be CPython SWARM_PY_MAJOR.SWARM_PY_MINOR.
 *   2. Otherwise dlopen a libpython with RTLD_GLOBAL: $SWARM_FMU_LIBPYTHON if set (and only it),
 *      else the one recorded at build time (resources/swarm_fmu_python.txt, "libpython=" line),
 *      else libpython3.X.so.1.0 / libpython3.X.so as the dynamic linker finds them, else a few
 *      usual folders. Python's home (stdlib) is set with Py_SetPythonHome unless PYTHONHOME is
 *      set: the recorded one for the recorded library, else the prefix holding lib/python3.X/os.py
 *      next to the library found.
 *   3. dlopen pythonfmu's binary (RTLD_LOCAL) next to this file and forward every fmi2* call.
 * If any step fails, one message goes to the FMI logger and fmi2Instantiate returns NULL.
 *
 * The status a call returns. pythonfmu's binary returns fmi2OK for every Python method that
 * returns (fmi2Discard for a doStep returning False): the slave (fmus/swarm_fmu_slave.py) reports
 * a refused call by logging it with its status. So the loader hands the host its own record as the
 * fmi2Component, gives pythonfmu a logger of its own (relay) with debug logging always on, and
 * returns the worst of what pythonfmu returned and the statuses logged during the call. What
 * reaches the host's logger follows FMI 2.0 (2.1.3, 2.1.5): a message with status fmi2Warning or
 * worse is always passed on (the status says the logger was called); an fmi2OK message is debug
 * logging, passed on only with loggingOn (fmi2Instantiate, fmi2SetDebugLogging) and, if the host
 * named categories, only in one of them. Messages are passed as printf formats ('%' doubled).
 *
 * At exit. pythonfmu 0.7.0's binary keeps its PyState in a global std::shared_ptr, destroyed
 * twice when the process exits: once as a C++ static (an atexit handler registered when the
 * binary is loaded), then again in its ELF destructor (onLibraryUnload assigns nullptr to the
 * destroyed pointer), which decrements a counter inside the freed block: glibc later aborts with
 * "corrupted double-linked list" or "free(): corrupted unsorted chunks", depending on the heap
 * (about half the runs of some call sequences). The loader registers its own exit handler after
 * loading the binary, so it runs first and calls the binary's finalizePythonInterpreter(): the
 * pointer is null before either destruction, and both become no-ops.
 *
 * The fast path (fmi2GetReal, fmi2SetReal, and fmi2DoStep of a model that declares its step pure).
 * Every Real of a swarm-fmu slave lives in one fixed-size buffer of doubles indexed by value
 * reference (`self.r`, an array.array('d') never resized), next to a small uint32 block `ctl`:
 *   ctl[0] FAST_MAGIC, ctl[1] n (value references 0..n-1), ctl[2] mode, ctl[3] stale bits,
 *   ctl[4 + vr]      FAST_FLAG if a get of vr may be served here, | the stale bits it must not have,
 *   ctl[4 + n + vr]  FAST_FLAG if a set of vr may be stored here (inputs), | the stale bits it raises.
 * The Python slave keeps mode (FAST_GET | FAST_SET [| FAST_STEP] in StepComplete, 0 in every other
 * state) and the stale bits (raised by the sets, cleared when it recomputes the outputs) current;
 * during fmi2Instantiate and fmi2Reset its constructor hands both addresses to this loader
 * (swarm_fmu_loader_register, through ctypes) and the loader keeps them with the instance. Then:
 *   - fmi2GetReal: in mode FAST_GET, if every value reference is < n, fast-readable and none of
 *     the stale bits it depends on is raised, the values are copied from the buffer here;
 *   - fmi2SetReal: in mode FAST_SET, if every value reference is < n and an input, the values are
 *     stored in the buffer (in order, so the last of a repeated one wins) and their stale bits raised;
 *   - fmi2DoStep: in mode FAST_STEP, with no stale bit raised, h > 0 finite and t finite, fmi2OK
 *     (the controller: its doStep only evaluates outputs that are not fresh);
 * exactly what the Python slave would do there (it logs nothing in those cases). Every other call
 * (n = 0, a NULL array, another state, an unknown or non-Real value reference, a set on an output or
 * a parameter, an output that must be computed first) goes to pythonfmu as before, unchanged. The
 * loader forgets the buffer before fmi2Reset and fmi2FreeInstance (pythonfmu drops the Python
 * instance that owns it) and after any call returning fmi2Fatal. Without a registration (no loader
 * at the slave's path, a build without it, ctypes missing) everything goes through pythonfmu.
 * swarm_fmu_loader_stats(component, counts) reports how many calls took which path (tests).
 *
 * The native step (fmi2DoStep of SatelliteDynamics and AttitudeReference) and the native refresh
 * (AttitudeController's lazy outputs). A model that declares
 * a native step appends to ctl, after the per-vr flags, its kind (swarm_fmu_native.h) and the value
 * references of the vectors its step reads and writes, and registers a second buffer x of doubles:
 * the state its step keeps that is not a Real variable (the dynamics: J^-1, the time of the next
 * step, the shadow switches so far, the substeps). In StepComplete its mode has FAST_NATIVE, and a
 * doStep with h > 0 finite and t finite runs swarm_fmu_native.c's transcription of the Python step
 * on r and x, here, without entering Python. Where the Python step would log (the motion became
 * non-finite) the native step writes nothing and the call goes to pythonfmu, which steps from the
 * same state and logs why. A model with a native refresh (the controller) has a fast getReal of
 * an output whose stale bits are raised computed here: the refresh computes the stale stages on r
 * and x and clears their bits, as the slave's refresh would, then the values are served from r; a
 * doStep with stale bits raised (a master that reads only after the step) refreshes them all.
 * Where the refresh declines (an input that is not finite or beyond 1e100, an attitude error that
 * cannot be formed), nothing is written and the call goes to pythonfmu. A block that is not well
 * formed (an unknown kind, a value reference beyond n, the wrong size of x) is refused: the slave
 * then gets no fast path at all.
 * A get/set whose value or value-reference array is NULL while n > 0 is refused here with fmi2Error
 * and one message (pythonfmu's binary would dereference it).
 *
 * What else pythonfmu's binary cannot take (found by tests/fmus/fmi_call_fuzz.py), refused here
 * with fmi2Error and one message: a NULL or non-UTF-8 instanceName (a NULL fmuResourceLocation
 * becomes this FMU's resources folder), a NULL or non-UTF-8 string in fmi2SetString, NULL state
 * or out pointers, a serialization buffer shorter than the state (a longer one gets only the
 * state's bytes), a state the slave answered None for (bytes that are no state of it). After any
 * fmi2Fatal pythonfmu's component holds released Python objects: the instance is dead, every call
 * returns fmi2Fatal without reaching pythonfmu, and fmi2FreeInstance frees only this record.
 *
 * Compiled by fmus/build.py at `swarm-fmu build` time:
 *   cc -shared -fPIC -O2 -ffp-contract=off -fno-builtin-pow -I<fmpy>/c-code -DSWARM_PY_MAJOR=3 -DSWARM_PY_MINOR=11
 *      -Wl,-z,nodelete -o <model>.so swarm_fmu_loader.c swarm_fmu_native.c -ldl -lm -lpthread
 * (nodelete: a host's dlclose never unloads it; pythonfmu's binary, which it loaded, stays too.)
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <stddef.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <wchar.h>

#include "fmi2Functions.h"
#include "swarm_fmu_native.h"

#ifndef SWARM_PY_MAJOR
#define SWARM_PY_MAJOR 3
#endif
#ifndef SWARM_PY_MINOR
#define SWARM_PY_MINOR 11
#endif
#define STR_(x) #x
#define STR(x) STR_(x)
#define PYVER STR(SWARM_PY_MAJOR) "." STR(SWARM_PY_MINOR)
#define ENV_LIBPYTHON "SWARM_FMU_LIBPYTHON"
#define RECORD_FILE "swarm_fmu_python.txt"
#define INNER_SUFFIX "_pythonfmu.so"

/* ---- the forwarded functions ------------------------------------------------------------ */
#define FMI2_FUNCS(X) \
    X(SetDebugLogging) X(Instantiate) X(FreeInstance) X(SetupExperiment) \
    X(EnterInitializationMode) X(ExitInitializationMode) X(Terminate) X(Reset) \
    X(GetReal) X(GetInteger) X(GetBoolean) X(GetString) \
    X(SetReal) X(SetInteger) X(SetBoolean) X(SetString) \
    X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate) X(SerializedFMUstateSize) \
    X(SerializeFMUstate) X(DeSerializeFMUstate) X(GetDirectionalDerivative) \
    X(SetRealInputDerivatives) X(GetRealOutputDerivatives) X(DoStep) X(CancelStep) \
    X(GetStatus) X(GetRealStatus) X(GetIntegerStatus) X(GetBooleanStatus) X(GetStringStatus)

static struct {
#define X(name) fmi2##name##TYPE *name;
    FMI2_FUNCS(X)
#undef X
} inner;

/* ---- at exit: pythonfmu's PyState, see the top of this file -------------------------------------------------- */
static void (*inner_finalize)(void);

static void finalize_inner(void)
{
    if (inner_finalize)
        inner_finalize();
}

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static int loaded = 0;          /* 1: inner resolved */
static char failure[4096];      /* why loading failed (kept: later instantiations report it too) */
static wchar_t home_w[PATH_MAX];

/* ---- helpers ---------------------------------------------------------------------------- */
static void say(const fmi2CallbackFunctions *cb, fmi2String instance, const char *msg)
{
    char clean[sizeof failure];
    size_t i;
    for (i = 0; msg[i] && i + 1 < sizeof clean; i++)
        clean[i] = msg[i] == '%' ? '#' : msg[i];     /* the message is a printf format for some hosts */
    clean[i] = 0;
    if (cb && cb->logger)
        cb->logger(cb->componentEnvironment, instance ? instance : "?", fmi2Error, "error", clean);
    else
        fprintf(stderr, "%s\n", clean);
}

static int is_file(const char *p)
{
    struct stat st;
    return p && *p && stat(p, &st) == 0 && S_ISREG(st.st_mode);
}

static int is_home(const char *prefix)
{
    char p[PATH_MAX];
    snprintf(p, sizeof p, "%s/lib/python" PYVER "/os.py", prefix);
    return is_file(p);
}

/* The folder of this library (binaries/linux64), without the trailing slash. */
static int self_dir(char *out, size_t n)
{
    Dl_info info;
    if (!dladdr((void *)&self_dir, &info) || !info.dli_fname)
        return 0;
    char real[PATH_MAX];
    if (!realpath(info.dli_fname, real))
        snprintf(real, sizeof real, "%s", info.dli_fname);
    char *slash = strrchr(real, '/');
    if (!slash)
        return 0;
    *slash = 0;
    snprintf(out, n, "%s", real);
    return 1;
}

static int self_name(char *out, size_t n)
{
    Dl_info info;
    if (!dladdr((void *)&self_name, &info) || !info.dli_fname)
        return 0;
    const char *base = strrchr(info.dli_fname, '/');
    base = base ? base + 1 : info.dli_fname;
    snprintf(out, n, "%s", base);
    char *dot = strstr(out, ".so");
    if (dot)
        *dot = 0;
    return 1;
}

/* A "key=value" line of resources/swarm_fmu_python.txt. */
static int recorded(const char *resources, const char *key, char *out, size_t n)
{
    char path[PATH_MAX], line[PATH_MAX + 64];
    snprintf(path, sizeof path, "%s/" RECORD_FILE, resources);
    FILE *f = fopen(path, "r");
    if (!f)
        return 0;
    size_t k = strlen(key);
    int found = 0;
    while (fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = 0;
        if (strncmp(line, key, k) == 0 && line[k] == '=') {
            snprintf(out, n, "%s", line + k + 1);
            found = 1;
            break;
        }
    }
    fclose(f);
    return found;
}

static int version_ok(const char *(*get_version)(void), char *got, size_t n)
{
    const char *v = get_version ? get_version() : NULL;
    snprintf(got, n, "%s", v ? v : "unknown");
    char *sp = strchr(got, ' ');
    if (sp)
        *sp = 0;
    return v && strncmp(v, PYVER ".", strlen(PYVER) + 1) == 0;
}

/* dlopen one candidate libpython globally; 1 if it is a CPython of the right version. */
static int try_libpython(const char *cand, char *tried, size_t n, void **handle)
{
    size_t used = strlen(tried);
    void *h = dlopen(cand, RTLD_NOW | RTLD_GLOBAL);
    if (!h) {
        snprintf(tried + used, n - used, "%s %s (%s)", used ? ";" : "", cand, dlerror());
        return 0;
    }
    char got[64];
    if (!version_ok((const char *(*)(void))dlsym(h, "Py_GetVersion"), got, sizeof got)) {
        snprintf(tried + used, n - used, "%s %s (Python %s, not " PYVER ")", used ? ";" : "", cand, got);
        dlclose(h);
        return 0;
    }
    *handle = h;
    return 1;
}

/* Where the libpython of handle h lives, its home: the prefix with lib/python3.X/os.py. */
static int home_of(void *h, char *out, size_t n)
{
    Dl_info info;
    void *sym = dlsym(h, "Py_GetVersion");
    if (!sym || !dladdr(sym, &info) || !info.dli_fname)
        return 0;
    char p[PATH_MAX];
    if (!realpath(info.dli_fname, p))
        return 0;
    for (int up = 0; up < 3; up++) {          /* <prefix>/lib/libpython, <prefix>/lib/<triplet>/libpython */
        char *slash = strrchr(p, '/');
        if (!slash || slash == p)
            return 0;
        *slash = 0;
        if (is_home(p)) {
            snprintf(out, n, "%s", p);
            return 1;
        }
    }
    return 0;
}

static int load_python(const char *resources, char *err, size_t n)
{
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized")) {     /* a Python host, or libpython preloaded */
        char got[64];
        if (!version_ok((const char *(*)(void))dlsym(RTLD_DEFAULT, "Py_GetVersion"), got, sizeof got)) {
            snprintf(err, n, "swarm-fmu: this FMU needs CPython " PYVER " but the host process runs Python %s; "
                     "use it from a CPython " PYVER " host, or rebuild it (swarm-fmu build) with the host's Python.", got);
            return 0;
        }
        return 1;
    }
    char tried[2048] = "", rec[PATH_MAX] = "", home[PATH_MAX] = "";
    void *h = NULL;
    int from_record = 0;
    const char *env = getenv(ENV_LIBPYTHON);
    if (env && *env) {
        try_libpython(env, tried, sizeof tried, &h);
    } else {
        if (recorded(resources, "libpython", rec, sizeof rec) && try_libpython(rec, tried, sizeof tried, &h))
            from_record = 1;
        const char *names[] = {"libpython" PYVER ".so.1.0", "libpython" PYVER ".so",
                               "/usr/lib/x86_64-linux-gnu/libpython" PYVER ".so.1.0", "/usr/lib64/libpython" PYVER ".so.1.0",
                               "/usr/local/lib/libpython" PYVER ".so.1.0", "/usr/lib/libpython" PYVER ".so.1.0", NULL};
        for (int i = 0; !h && names[i]; i++)
            try_libpython(names[i], tried, sizeof tried, &h);
    }
    if (!h) {
        snprintf(err, n, "swarm-fmu: no CPython " PYVER " shared library (libpython" PYVER ".so.1.0) could be loaded; tried:%s. "
                 "Install a CPython " PYVER " with a shared libpython (Debian/Ubuntu: apt install libpython" PYVER "), "
                 "or set " ENV_LIBPYTHON "=/path/to/libpython" PYVER ".so.1.0.", tried);
        return 0;
    }
    /* Python's home, so Py_Initialize finds the stdlib (a pyenv Python needs it). */
    const char *env_home = getenv("PYTHONHOME");
    if (!(env_home && *env_home)) {
        int ok = 0;
        if (from_record && recorded(resources, "home", home, sizeof home) && is_home(home))
            ok = 1;
        if (!ok)
            ok = home_of(h, home, sizeof home);
        void (*set_home)(const wchar_t *) = (void (*)(const wchar_t *))dlsym(h, "Py_SetPythonHome");
        if (ok && set_home && mbstowcs(home_w, home, PATH_MAX - 1) != (size_t)-1)
            set_home(home_w);
    }
    return 1;
}

static int load_inner(char *err, size_t n)
{
    char dir[PATH_MAX], name[256], path[PATH_MAX + 300];
    if (!self_dir(dir, sizeof dir) || !self_name(name, sizeof name)) {
        snprintf(err, n, "swarm-fmu: the loader cannot find its own file (dladdr failed)");
        return 0;
    }
    snprintf(path, sizeof path, "%s/%s" INNER_SUFFIX, dir, name);
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        snprintf(err, n, "swarm-fmu: cannot load pythonfmu's binary %s: %s", path, dlerror());
        return 0;
    }
#define X(fn) inner.fn = (fmi2##fn##TYPE *)dlsym(h, "fmi2" #fn);
    FMI2_FUNCS(X)
#undef X
    if (!inner.Instantiate || !inner.FreeInstance || !inner.DoStep) {
        snprintf(err, n, "swarm-fmu: %s does not export the FMI 2.0 functions", path);
        return 0;
    }
    /* registered after the binary's own static destructors, so it runs before them at exit */
    inner_finalize = (void (*)(void))dlsym(h, "finalizePythonInterpreter");
    if (inner_finalize)
        atexit(finalize_inner);
    return 1;
}

/* The resources folder: binaries/linux64/../../resources, else from the URI. */
static void resources_dir(fmi2String uri, char *out, size_t n)
{
    char dir[PATH_MAX];
    if (self_dir(dir, sizeof dir)) {
        snprintf(out, n, "%s/../../resources", dir);
        char probe[PATH_MAX + 32];
        snprintf(probe, sizeof probe, "%s/" RECORD_FILE, out);
        if (is_file(probe))
            return;
    }
    const char *p = uri ? uri : "";
    if (strncmp(p, "file://", 7) == 0)
        p += 7;
    if (strncmp(p, "localhost/", 10) == 0)
        p += 9;
    size_t j = 0;
    for (size_t i = 0; p[i] && j + 1 < n; i++) {       /* percent-decoding */
        if (p[i] == '%' && p[i + 1] && p[i + 2]) {
            char hex[3] = {p[i + 1], p[i + 2], 0};
            out[j++] = (char)strtol(hex, NULL, 16);
            i += 2;
        } else {
            out[j++] = p[i];
        }
    }
    out[j] = 0;
}

/* ---- per-instance record: the host's logger and the worst status logged in a call ---------- */
#define INST_MAGIC 0x53574d49u            /* "SWMI" */
#define FAST_MAGIC 0x53574650u            /* "SWFP": the slave's ctl block */
#define FAST_GET 1u                       /* ctl[2] bits */
#define FAST_SET 2u
#define FAST_STEP 4u
#define FAST_NATIVE 8u
#define FAST_FLAG 0x80000000u             /* per-vr: may be served here */
#define FAST_BITS 0x7fffffffu             /* per-vr: stale bits */
#define FAST_HDR 4
#define FAST_MAX_N 1000000u
enum { STAT_GET_FAST, STAT_SET_FAST, STAT_STEP_FAST, STAT_GET_FWD, STAT_SET_FWD, STAT_STEP_FWD, STAT_N };

typedef struct {
    unsigned magic;
    fmi2Status worst;                     /* the worst status logged during the current call */
    fmi2Component inner;                  /* pythonfmu's component */
    fmi2CallbackFunctions cb;             /* what pythonfmu got (it keeps the pointer) */
    fmi2CallbackLogger host_logger;
    fmi2ComponentEnvironment host_env;
    int debug;                            /* the host's loggingOn */
    size_t ncats;
    char **cats;                          /* the host's categories (copies), none: all */
    char *name;                           /* the instance name, for the loader's own messages */
    double *fast_r;                       /* the slave's Reals by value reference (NULL: no fast path) */
    uint32_t *fast_ctl;                   /* its header and per-vr flags (see the top of this file) */
    uint32_t fast_n;                      /* value references 0 .. fast_n - 1 */
    native_step_fn native;                /* the model's native step (NULL: none) */
    native_refresh_fn refresh;            /* its native refresh of stale outputs (NULL: none) */
    const uint32_t *native_off;           /* its value references (in ctl, after the flags) */
    double *native_x;                     /* its own state */
    int dead;                             /* a call returned fmi2Fatal: pythonfmu released the Python instance */
    unsigned long long count[STAT_N];     /* calls served here / forwarded, by kind */
} Inst;

/* ---- the fast path: see the top of this file --------------------------------------------------- */
static __thread Inst *registering;        /* the instance in fmi2Instantiate/fmi2Reset on this thread */

static void fast_off(Inst *r)
{
    r->fast_r = NULL;
    r->fast_ctl = NULL;
    r->fast_n = 0;
    r->native = NULL;
    r->refresh = NULL;
    r->native_off = NULL;
    r->native_x = NULL;
}

/* the native steps by kind: the function, the number of value references it takes (ctl) with the
 * width of each vector, and the size of its own state x */
static const struct {
    native_step_fn fn;
    native_refresh_fn refresh;
    uint32_t noff;
    uint8_t width[NATIVE_MAX_OFFS];
    uint32_t nx;
} natives[NATIVE_KINDS] = {
    [NATIVE_DYNAMICS] = {swarm_fmu_native_dynamics, NULL, DYN_OFFS, {9, 3, 1, 3, 3, 3, 3, 3, 3}, DYN_XS},
    [NATIVE_REFERENCE] = {swarm_fmu_native_reference, NULL, REF_OFFS, {3, 3, 3, 3, 3, 3}, REF_XS},
    [NATIVE_CONTROLLER] = {NULL, swarm_fmu_native_controller, CTL_OFFS, {15, 5, 9, 1, 1, 1, 1, 1, 10, 6}, CTL_XS},
};

/* the stale stages `bits` computed by r's native refresh, if it has one and its mode allows it
 * (StepComplete): 1 if they are current now, 0 if the call must go to pythonfmu */
static int refreshed(Inst *r, uint32_t *ctl, uint32_t bits)
{
    return r->refresh && (ctl[2] & FAST_NATIVE) && r->refresh(r->fast_r, r->native_x, r->native_off, &ctl[3], bits);
}

/* The native block of ctl (ctl[FAST_HDR + 2n] on, len words): 1 if absent or well formed (and
 * then taken), 0 if not. */
static int native_take(Inst *r, const uint32_t *ctl, uint32_t n, uint32_t len, double *x, uint32_t nx)
{
    if (len == 0)
        return 1;
    uint32_t kind = ctl[0];
    if (kind <= NATIVE_NONE || kind >= NATIVE_KINDS || len != 1 + natives[kind].noff || !x || nx != natives[kind].nx)
        return 0;
    for (uint32_t k = 0; k < natives[kind].noff; k++)
        if (ctl[1 + k] >= n || natives[kind].width[k] > n - ctl[1 + k])
            return 0;
    r->native = natives[kind].fn;
    r->refresh = natives[kind].refresh;
    r->native_off = ctl + 1;
    r->native_x = x;
    return 1;
}

/* Called by the Python slave's constructor (ctypes) while pythonfmu instantiates it: 1 if this
 * loader is instantiating or resetting an instance on this thread and the block (ctl_len words,
 * with a native block after the flags or not) is well formed; x (nx doubles): a native step's state. */
int swarm_fmu_loader_register(double *reals, uint32_t *ctl, uint32_t n, uint32_t ctl_len, double *x, uint32_t nx)
{
    Inst *r = registering;
    if (!r || !reals || !ctl || n == 0 || n > FAST_MAX_N || ctl[0] != FAST_MAGIC || ctl[1] != n
        || ctl_len < FAST_HDR + 2 * n || ctl_len - (FAST_HDR + 2 * n) > 64)
        return 0;
    fast_off(r);
    if (!native_take(r, ctl + FAST_HDR + 2 * n, n, ctl_len - (FAST_HDR + 2 * n), x, nx))
        return 0;
    r->fast_r = reals;
    r->fast_ctl = ctl;
    r->fast_n = n;
    return 1;
}

static void free_cats(Inst *r)
{
    for (size_t i = 0; i < r->ncats; i++)
        free(r->cats[i]);
    free(r->cats);
    r->cats = NULL;
    r->ncats = 0;
}

static int wanted(const Inst *r, fmi2Status status, fmi2String category)
{
    if (status >= fmi2Warning)            /* FMI 2.0: warnings and errors are always logged */
        return 1;
    if (!r->debug)
        return 0;
    if (r->ncats == 0)
        return 1;
    for (size_t i = 0; i < r->ncats; i++)
        if (category && strcmp(r->cats[i], category) == 0)
            return 1;
    return 0;
}

/* pythonfmu's logger: records the status, passes the message on as the host asked. pythonfmu
 * passes the text as the format, with no arguments: for the host it becomes a format again. */
static void relay(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                  fmi2String message, ...)
{
    Inst *r = (Inst *)env;
    if (!r)
        return;
    if (status > r->worst && status <= fmi2Fatal)
        r->worst = status;
    if (!r->host_logger || !wanted(r, status, category))
        return;
    const char *msg = message ? message : "";
    if (!strchr(msg, '%')) {
        r->host_logger(r->host_env, name, status, category, msg);
        return;
    }
    size_t n = strlen(msg), k = 0;
    char *esc = malloc(2 * n + 1);
    if (!esc) {
        r->host_logger(r->host_env, name, status, category, "(message dropped: out of memory)");
        return;
    }
    for (size_t i = 0; i < n; i++) {
        esc[k++] = msg[i];
        if (msg[i] == '%')
            esc[k++] = '%';
    }
    esc[k] = 0;
    r->host_logger(r->host_env, name, status, category, esc);
    free(esc);
}

/* The instance behind a host's component, or NULL (then the call returns fmi2Error). */
static inline Inst *inst(fmi2Component c)
{
    Inst *r = (Inst *)c;
    return (r && r->magic == INST_MAGIC) ? r : NULL;
}

/* Strict UTF-8, as Python decodes it (no overlong forms, no surrogates, at most U+10FFFF):
 * pythonfmu builds a str from every string a host passes, and a failure there is fatal. */
static int utf8_ok(const char *str)
{
    const unsigned char *p = (const unsigned char *)str;
    while (*p) {
        unsigned c = *p, n, min, cp;
        if (c < 0x80) { p++; continue; }
        if (c >= 0xc2 && c <= 0xdf) { n = 1; cp = c & 0x1f; min = 0x80; }
        else if (c >= 0xe0 && c <= 0xef) { n = 2; cp = c & 0x0f; min = 0x800; }
        else if (c >= 0xf0 && c <= 0xf4) { n = 3; cp = c & 0x07; min = 0x10000; }
        else return 0;
        for (unsigned i = 1; i <= n; i++) {
            if ((p[i] & 0xc0) != 0x80)
                return 0;
            cp = (cp << 6) | (p[i] & 0x3f);
        }
        if (cp < min || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff))
            return 0;
        p += n + 1;
    }
    return 1;
}

/* Python's None (the slave's answer for bytes or a state that is not one of its states). */
static void *py_none(void)
{
    static void *none;
    if (!none)
        none = dlsym(RTLD_DEFAULT, "_Py_NoneStruct");
    return none;
}

static fmi2Status done(Inst *r, fmi2Status st);
static fmi2Status gone(Inst *r, const char *fn);

/* ---- FMI 2.0 ---------------------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    pthread_mutex_lock(&lock);
    if (!loaded && !failure[0]) {
        char resources[PATH_MAX];
        resources_dir(fmuResourceLocation, resources, sizeof resources);
        if (load_python(resources, failure, sizeof failure) && load_inner(failure, sizeof failure))
            loaded = 1;
    }
    int ok = loaded;
    pthread_mutex_unlock(&lock);
    if (!ok) {
        say(functions, instanceName, failure);
        return NULL;
    }
    if (!instanceName || !utf8_ok(instanceName)) {     /* pythonfmu: std::string(NULL) aborts, a bad name is fatal */
        say(functions, instanceName && utf8_ok(instanceName) ? instanceName : "?",
            "swarm-fmu: fmi2Instantiate: instanceName must be a UTF-8 string (FMI 2.0), got NULL or invalid UTF-8");
        return NULL;
    }
    char own_uri[PATH_MAX + 16];
    if (!fmuResourceLocation) {           /* pythonfmu would abort (std::string(NULL)): our own resources folder */
        char dir[PATH_MAX];
        if (!self_dir(dir, sizeof dir)) {
            say(functions, instanceName, "swarm-fmu: fmi2Instantiate: fmuResourceLocation is NULL");
            return NULL;
        }
        snprintf(own_uri, sizeof own_uri, "file://%s/../../resources", dir);
        fmuResourceLocation = own_uri;
    }
    Inst *r = calloc(1, sizeof *r);
    if (!r) {
        say(functions, instanceName, "swarm-fmu: out of memory");
        return NULL;
    }
    r->magic = INST_MAGIC;
    r->name = strdup(instanceName ? instanceName : "?");
    r->host_logger = functions ? functions->logger : NULL;
    r->host_env = functions ? functions->componentEnvironment : NULL;
    r->debug = loggingOn == fmi2True;
    if (functions)
        r->cb = *functions;
    r->cb.logger = relay;                 /* pythonfmu's debug logging is always on: relay filters */
    r->cb.componentEnvironment = r;
    registering = r;                      /* the slave's constructor registers its buffer */
    r->inner = inner.Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, &r->cb, visible, fmi2True);
    registering = NULL;
    if (!r->inner) {
        r->magic = 0;
        free(r->name);
        free(r);
        return NULL;
    }
    return r;
}

/* Every other call forwards to pythonfmu with its component and returns the worse of what it
 * returned and what was logged during the call; a component that is not one of ours (NULL, or
 * already freed) is refused with fmi2Error. */
#define FWD(fn, params, args)                                   \
    fmi2Status fmi2##fn params                                  \
    {                                                           \
        Inst *r = inst(c);                                      \
        if (!r || !inner.fn) return fmi2Error;                  \
        if (r->dead) return gone(r, "fmi2" #fn);                \
        r->worst = fmi2OK;                                      \
        fmi2Status st_ = inner.fn args;                         \
        return done(r, st_);                                    \
    }

/* The status of a forwarded call: the worse of what pythonfmu returned and what it logged. After
 * fmi2Fatal pythonfmu may have dropped the Python instance, and with it the shared buffer. */
static fmi2Status done(Inst *r, fmi2Status st)
{
    if (r->worst > st)
        st = r->worst;
    if (st >= fmi2Fatal) {
        fast_off(r);
        r->dead = 1;                      /* pythonfmu released its Python objects: never call it again */
    }
    return st;
}

/* A call on an instance after fmi2Fatal: pythonfmu's component holds released Python objects
 * (its exception handler dropped them), so nothing is forwarded; fmi2Fatal again, one message. */
static fmi2Status gone(Inst *r, const char *fn)
{
    char msg[200];
    snprintf(msg, sizeof msg, "%s: %s: the instance failed with fmi2Fatal before; only fmi2FreeInstance is possible",
             r->name ? r->name : "?", fn);
    relay(r, r->name ? r->name : "?", fmi2Fatal, "logStatusFatal", msg);
    return fmi2Fatal;
}

void fmi2FreeInstance(fmi2Component c)
{
    Inst *r = inst(c);
    if (!r)
        return;
    fast_off(r);                          /* pythonfmu drops the Python instance and its buffer */
    if (!r->dead)                         /* else its destructor would release the Python objects again */
        inner.FreeInstance(r->inner);
    r->magic = 0;
    free_cats(r);
    free(r->name);
    free(r);
}

/* Kept here (pythonfmu logs everything to relay, which filters): loggingOn, and the categories. */
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[])
{
    Inst *r = inst(c);
    if (!r)
        return fmi2Error;
    if (n > 0 && !cats) {
        relay(r, r->name ? r->name : "?", fmi2Error, "logStatusError", "fmi2SetDebugLogging: nCategories > 0 but categories is NULL");
        return fmi2Error;
    }
    for (size_t i = 0; i < n; i++)
        if (!cats[i]) {
            relay(r, r->name ? r->name : "?", fmi2Error, "logStatusError", "fmi2SetDebugLogging: a category is NULL");
            return fmi2Error;
        }
    char **copy = n ? calloc(n, sizeof *copy) : NULL;
    if (n && !copy)
        return fmi2Error;
    for (size_t i = 0; i < n; i++)
        if (!(copy[i] = strdup(cats[i]))) {
            while (i--)
                free(copy[i]);
            free(copy);
            return fmi2Error;
        }
    free_cats(r);
    r->cats = copy;
    r->ncats = n;
    r->debug = on == fmi2True;
    return fmi2OK;
}

FWD(SetupExperiment, (fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real t0, fmi2Boolean stopDef, fmi2Real t1),
    (r->inner, tolDef, tol, t0, stopDef, t1))
FWD(EnterInitializationMode, (fmi2Component c), (r->inner))
FWD(ExitInitializationMode, (fmi2Component c), (r->inner))
FWD(Terminate, (fmi2Component c), (r->inner))

/* pythonfmu's reset makes a new Python instance (after dropping the old one and its buffer): it
 * registers its own buffer during the call. */
fmi2Status fmi2Reset(fmi2Component c)
{
    Inst *r = inst(c);
    if (!r || !inner.Reset)
        return fmi2Error;
    if (r->dead)
        return gone(r, "fmi2Reset");
    fast_off(r);
    r->worst = fmi2OK;
    registering = r;
    fmi2Status st = inner.Reset(r->inner);
    registering = NULL;
    return done(r, st);
}

/* A value-reference or value array that is NULL while n > 0: refused here (pythonfmu would
 * dereference it), with one message, as the slave refuses a bad call. */
static int null_arrays(Inst *r, const char *fn, size_t n, const void *vr, const void *v)
{
    if (n == 0 || (vr && v))
        return 0;
    char msg[160];
    snprintf(msg, sizeof msg, "%s: %s: the %s array is NULL but nvr = %zu", r->name ? r->name : "?", fn,
             vr ? "value" : "value reference", n);
    relay(r, r->name ? r->name : "?", fmi2Error, "logStatusError", msg);
    return 1;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    Inst *r = inst(c);
    if (!r || !inner.GetReal)
        return fmi2Error;
    if (null_arrays(r, "fmi2GetReal", n, vr, v))
        return fmi2Error;
    uint32_t *ctl = r->fast_ctl;
    if (ctl && n && (ctl[2] & FAST_GET)) {
        const uint32_t m = r->fast_n, *flag = ctl + FAST_HDR;
        uint32_t need = 0;                /* the stale bits the values need clear */
        size_t i;
        for (i = 0; i < n; i++) {
            const uint32_t k = vr[i];
            if (k >= m || !(flag[k] & FAST_FLAG))
                break;
            need |= flag[k];
        }
        need &= ctl[3] & FAST_BITS;
        if (i == n && (!need || refreshed(r, ctl, need))) {
            const double *x = r->fast_r;
            for (i = 0; i < n; i++)
                v[i] = x[vr[i]];
            r->count[STAT_GET_FAST]++;
            return fmi2OK;
        }
    }
    r->count[STAT_GET_FWD]++;
    if (r->dead)
        return gone(r, "fmi2GetReal");
    r->worst = fmi2OK;
    return done(r, inner.GetReal(r->inner, vr, n, v));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    Inst *r = inst(c);
    if (!r || !inner.SetReal)
        return fmi2Error;
    if (null_arrays(r, "fmi2SetReal", n, vr, v))
        return fmi2Error;
    uint32_t *ctl = r->fast_ctl;
    if (ctl && n && (ctl[2] & FAST_SET)) {
        const uint32_t m = r->fast_n, *flag = ctl + FAST_HDR + m;
        uint32_t raise = 0;
        size_t i;
        for (i = 0; i < n; i++) {
            const uint32_t k = vr[i];
            if (k >= m || !(flag[k] & FAST_FLAG))
                break;
            raise |= flag[k];
        }
        if (i == n) {
            double *x = r->fast_r;
            for (i = 0; i < n; i++)
                x[vr[i]] = v[i];
            ctl[3] |= raise & FAST_BITS;
            r->count[STAT_SET_FAST]++;
            return fmi2OK;
        }
    }
    r->count[STAT_SET_FWD]++;
    if (r->dead)
        return gone(r, "fmi2SetReal");
    r->worst = fmi2OK;
    return done(r, inner.SetReal(r->inner, vr, n, v));
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    Inst *r = inst(c);
    if (!r || !inner.DoStep)
        return fmi2Error;
    uint32_t *ctl = r->fast_ctl;
    /* x - x == 0 exactly when x is finite, as the slave tests it */
    if (ctl && (ctl[2] & (FAST_STEP | FAST_NATIVE)) && h > 0.0 && h - h == 0.0 && t - t == 0.0) {
        const uint32_t stale = ctl[3] & FAST_BITS;
        if ((ctl[2] & FAST_STEP) && (!stale || refreshed(r, ctl, stale))) {
            r->count[STAT_STEP_FAST]++;
            return fmi2OK;
        }
        if ((ctl[2] & FAST_NATIVE) && r->native && r->native(r->fast_r, r->native_x, r->native_off, &ctl[3], t, h)) {
            r->count[STAT_STEP_FAST]++;
            return fmi2OK;
        }
    }
    r->count[STAT_STEP_FWD]++;
    if (r->dead)
        return gone(r, "fmi2DoStep");
    r->worst = fmi2OK;
    return done(r, inner.DoStep(r->inner, t, h, noSetPrior));
}

/* For tests: the calls of instance c served here and forwarded, {get, set, doStep served here,
 * get, set, doStep forwarded}; returns 0 if c is not an instance of this loader, 2 if it has the
 * fast path now, else 1. */
int swarm_fmu_loader_stats(fmi2Component c, unsigned long long counts[STAT_N])
{
    Inst *r = inst(c);
    if (!r)
        return 0;
    if (counts)
        memcpy(counts, r->count, sizeof r->count);
    return r->fast_ctl ? 2 : 1;
}

/* The other get/set calls: forwarded, after refusing NULL arrays with n > 0. */
#define FWD_ARRAYS(fn, T)                                                                   \
    fmi2Status fmi2##fn(fmi2Component c, const fmi2ValueReference vr[], size_t n, T v[])   \
    {                                                                                       \
        Inst *r = inst(c);                                                                  \
        if (!r || !inner.fn) return fmi2Error;                                              \
        if (null_arrays(r, "fmi2" #fn, n, vr, v)) return fmi2Error;                         \
        if (r->dead) return gone(r, "fmi2" #fn);                                            \
        if (!strings_ok(r, "fmi2" #fn, n, (const void *)v, STRINGS_##fn)) return fmi2Error;  \
        r->worst = fmi2OK;                                                                  \
        return done(r, inner.fn(r->inner, vr, n, v));                                       \
    }
enum { STRINGS_GetInteger = 0, STRINGS_GetBoolean = 0, STRINGS_GetString = 0, STRINGS_SetInteger = 0, STRINGS_SetBoolean = 0,
       STRINGS_SetString = 1 };

/* fmi2SetString: every string non-NULL and UTF-8 (pythonfmu's str of one that is not is fatal). */
static int strings_ok(Inst *r, const char *fn, size_t n, const void *values, int strings)
{
    if (!strings)
        return 1;
    const fmi2String *v = (const fmi2String *)values;
    for (size_t i = 0; i < n; i++)
        if (!v[i] || !utf8_ok(v[i])) {
            char msg[200];
            snprintf(msg, sizeof msg, "%s: %s: value %zu is %s: FMI 2.0 strings are UTF-8", r->name ? r->name : "?", fn,
                     i + 1, v[i] ? "not valid UTF-8" : "NULL");
            relay(r, r->name ? r->name : "?", fmi2Error, "logStatusError", msg);
            return 0;
        }
    return 1;
}

FWD_ARRAYS(GetInteger, fmi2Integer)
FWD_ARRAYS(GetBoolean, fmi2Boolean)
FWD_ARRAYS(GetString, fmi2String)
FWD_ARRAYS(SetInteger, const fmi2Integer)
FWD_ARRAYS(SetBoolean, const fmi2Boolean)
FWD_ARRAYS(SetString, const fmi2String)
/* FMU states. pythonfmu's state is the Python object the slave returned; it dereferences every
 * pointer it gets, and copies `size` bytes out of the serialized state whatever its length. So
 * NULL pointers are refused here, a buffer shorter than fmi2SerializedFMUstateSize is refused and
 * only the state's own bytes are copied into a longer one, a state that is None (what the slave
 * returns for bytes that are no state of it, or a failed get) is freed and refused, and a freed
 * state is set to NULL (FMI 2.0). */
static fmi2Status refuse(Inst *r, const char *fn, const char *why)
{
    char msg[200];
    snprintf(msg, sizeof msg, "%s: %s: %s", r->name ? r->name : "?", fn, why);
    relay(r, r->name ? r->name : "?", fmi2Error, "logStatusError", msg);
    return fmi2Error;
}

#define STATE_CALL(fn)                                          \
    Inst *r = inst(c);                                          \
    if (!r || !inner.fn) return fmi2Error;                      \
    if (r->dead) return gone(r, "fmi2" #fn);

/* a state the slave answered None: free it, refuse */
static fmi2Status none_state(Inst *r, const char *fn, fmi2FMUstate *s, fmi2Status st, const char *why)
{
    if (st <= fmi2Warning && *s && *s == py_none()) {
        inner.FreeFMUstate(r->inner, s);
        *s = NULL;
        refuse(r, fn, why);
        return fmi2Error;
    }
    return st;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    STATE_CALL(GetFMUstate)
    if (!s)
        return refuse(r, "fmi2GetFMUstate", "FMUstate is NULL");
    r->worst = fmi2OK;
    fmi2Status st = done(r, inner.GetFMUstate(r->inner, s));
    return r->dead ? st : none_state(r, "fmi2GetFMUstate", s, st, "the state could not be taken");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    STATE_CALL(SetFMUstate)
    if (!s)
        return refuse(r, "fmi2SetFMUstate", "FMUstate is NULL");
    r->worst = fmi2OK;
    return done(r, inner.SetFMUstate(r->inner, s));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    STATE_CALL(FreeFMUstate)
    if (!s)
        return refuse(r, "fmi2FreeFMUstate", "the FMUstate pointer is NULL");
    if (!*s)
        return fmi2OK;                    /* FMI 2.0: nothing to free */
    r->worst = fmi2OK;
    fmi2Status st = done(r, inner.FreeFMUstate(r->inner, s));
    if (st <= fmi2Warning)
        *s = NULL;
    return st;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size)
{
    STATE_CALL(SerializedFMUstateSize)
    if (!s || !size)
        return refuse(r, "fmi2SerializedFMUstateSize", s ? "size is NULL" : "FMUstate is NULL");
    r->worst = fmi2OK;
    return done(r, inner.SerializedFMUstateSize(r->inner, s, size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size)
{
    STATE_CALL(SerializeFMUstate)
    if (!s || (!b && size > 0))
        return refuse(r, "fmi2SerializeFMUstate", s ? "the byte array is NULL" : "FMUstate is NULL");
    size_t need = 0;
    r->worst = fmi2OK;
    fmi2Status st = done(r, inner.SerializedFMUstateSize(r->inner, s, &need));
    if (st > fmi2Warning)
        return st;
    if (size < need) {
        char why[120];
        snprintf(why, sizeof why, "size = %zu but the serialized state has %zu bytes (fmi2SerializedFMUstateSize)",
                 size, need);
        return refuse(r, "fmi2SerializeFMUstate", why);
    }
    if (need == 0)
        return st;
    r->worst = fmi2OK;
    return done(r, inner.SerializeFMUstate(r->inner, s, b, need));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s)
{
    STATE_CALL(DeSerializeFMUstate)
    if (!s || (!b && size > 0))
        return refuse(r, "fmi2DeSerializeFMUstate", s ? "the byte array is NULL" : "FMUstate is NULL");
    if (size > (size_t)PTRDIFF_MAX)
        return refuse(r, "fmi2DeSerializeFMUstate", "size is too large");
    fmi2FMUstate got = NULL;
    r->worst = fmi2OK;
    fmi2Status st = done(r, inner.DeSerializeFMUstate(r->inner, b ? b : "", size, &got));
    if (r->dead)
        return st;
    st = none_state(r, "fmi2DeSerializeFMUstate", &got, st, "the bytes are not a serialized state of this FMU");
    if (st <= fmi2Warning)
        *s = got;
    return st;
}
FWD(GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],
                               size_t nz, const fmi2Real dv[], fmi2Real dz[]), (r->inner, u, nu, z, nz, dv, dz))
FWD(SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],
                              const fmi2Real v[]), (r->inner, vr, n, order, v))
FWD(GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],
                               fmi2Real v[]), (r->inner, vr, n, order, v))
FWD(CancelStep, (fmi2Component c), (r->inner))
/* the five status inquiries: a NULL value pointer is refused, the rest forwarded */
#define FWD_STATUS(fn, T)                                                   \
    fmi2Status fmi2##fn(fmi2Component c, const fmi2StatusKind k, T *v)      \
    {                                                                       \
        STATE_CALL(fn)                                                      \
        if (!v)                                                             \
            return refuse(r, "fmi2" #fn, "value is NULL");                  \
        r->worst = fmi2OK;                                                  \
        return done(r, inner.fn(r->inner, k, v));                           \
    }
FWD_STATUS(GetStatus, fmi2Status)
FWD_STATUS(GetRealStatus, fmi2Real)
FWD_STATUS(GetIntegerStatus, fmi2Integer)
FWD_STATUS(GetBooleanStatus, fmi2Boolean)
FWD_STATUS(GetStringStatus, fmi2String)
