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
 * Compiled by fmus/build.py at `swarm-fmu build` time:
 *   cc -shared -fPIC -O2 -I<fmpy>/c-code -DSWARM_PY_MAJOR=3 -DSWARM_PY_MINOR=11 -Wl,-z,nodelete
 *      -o <model>.so swarm_fmu_loader.c -ldl -lpthread
 * (nodelete: a host's dlclose never unloads it; pythonfmu's binary, which it loaded, stays too.)
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <wchar.h>

#include "fmi2Functions.h"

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
} Inst;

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
    r->inner = inner.Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, &r->cb, visible, fmi2True);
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
        r->worst = fmi2OK;                                      \
        fmi2Status st_ = inner.fn args;                         \
        return st_ > r->worst ? st_ : r->worst;                 \
    }

void fmi2FreeInstance(fmi2Component c)
{
    Inst *r = inst(c);
    if (!r)
        return;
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
FWD(Reset, (fmi2Component c), (r->inner))
FWD(GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]), (r->inner, vr, n, v))
FWD(GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]), (r->inner, vr, n, v))
FWD(GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]), (r->inner, vr, n, v))
FWD(GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]), (r->inner, vr, n, v))
FWD(SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]), (r->inner, vr, n, v))
FWD(SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]), (r->inner, vr, n, v))
FWD(SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]), (r->inner, vr, n, v))
FWD(SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]), (r->inner, vr, n, v))
FWD(GetFMUstate, (fmi2Component c, fmi2FMUstate *s), (r->inner, s))
FWD(SetFMUstate, (fmi2Component c, fmi2FMUstate s), (r->inner, s))
FWD(FreeFMUstate, (fmi2Component c, fmi2FMUstate *s), (r->inner, s))
FWD(SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t *size), (r->inner, s, size))
FWD(SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size), (r->inner, s, b, size))
FWD(DeSerializeFMUstate, (fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s), (r->inner, b, size, s))
FWD(GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],
                               size_t nz, const fmi2Real dv[], fmi2Real dz[]), (r->inner, u, nu, z, nz, dv, dz))
FWD(SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],
                              const fmi2Real v[]), (r->inner, vr, n, order, v))
FWD(GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],
                               fmi2Real v[]), (r->inner, vr, n, order, v))
FWD(DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior), (r->inner, t, h, noSetPrior))
FWD(CancelStep, (fmi2Component c), (r->inner))
FWD(GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (r->inner, k, v))
FWD(GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v), (r->inner, k, v))
FWD(GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), (r->inner, k, v))
FWD(GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v), (r->inner, k, v))
FWD(GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (r->inner, k, v))
