/* A minimal FMI 2.0 co-simulation host for the hosting tests: no Python, nothing preloaded.
 *
 *   chost [--sequential] [--no-free] [--steps N] SPEC...
 *   SPEC = BINARY|RESOURCE_URI|GUID|NAME|SETS|GETS
 *   SETS = vr=value,vr=value,...   (Real, before initialization)    GETS = vr,vr,...  (Real)
 *
 * Side by side (default): instantiate every SPEC, set, initialize, N doSteps of 0.01 s in turn,
 * print "NAME vr=value ..." of the GETS, terminate and free each. --sequential: one SPEC after
 * the other, each from dlopen to free. --no-free: never terminate nor free (the host exits with
 * live instances). Exit 0 if all went well, 3 if an instance could not be created (its logger
 * message is printed), 4 on any other FMI error.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    char *binary, *uri, *guid, *name, *sets, *gets;
    void *lib;
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *do_step;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2TerminateTYPE *terminate;
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    char buf[8192];
    va_list ap;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message, ap);
    va_end(ap);
    printf("LOG %s [%d] %s: %s\n", name ? name : "?", (int)status, category ? category : "", buf);
    fflush(stdout);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static char *field(char **s)
{
    char *start = *s, *bar = strchr(start, '|');
    if (bar) {
        *bar = 0;
        *s = bar + 1;
    } else {
        *s = start + strlen(start);
    }
    return start;
}

static int load(Fmu *f)
{
    f->lib = dlopen(f->binary, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        printf("DLOPEN %s\n", dlerror());
        return 0;
    }
#define SYM(member, name) f->member = (void *)dlsym(f->lib, name)
    SYM(instantiate, "fmi2Instantiate"); SYM(free_instance, "fmi2FreeInstance");
    SYM(setup, "fmi2SetupExperiment"); SYM(enter, "fmi2EnterInitializationMode");
    SYM(exit_init, "fmi2ExitInitializationMode"); SYM(do_step, "fmi2DoStep");
    SYM(set_real, "fmi2SetReal"); SYM(get_real, "fmi2GetReal"); SYM(terminate, "fmi2Terminate");
    return f->instantiate != NULL;
}

static int start(Fmu *f)
{
    f->c = f->instantiate(f->name, fmi2CoSimulation, f->guid, f->uri, &callbacks, fmi2False, fmi2False);
    if (!f->c) {
        printf("NULL %s\n", f->name);
        return 3;
    }
    if (f->setup(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning || f->enter(f->c) > fmi2Warning)
        return 4;
    char *sets = strdup(f->sets), *tok, *save = NULL;
    for (tok = strtok_r(sets, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(tok, NULL, 10);
        char *eq = strchr(tok, '=');
        fmi2Real v = eq ? strtod(eq + 1, NULL) : 0.0;
        if (f->set_real(f->c, &vr, 1, &v) > fmi2Warning)
            return 4;
    }
    free(sets);
    return f->exit_init(f->c) > fmi2Warning ? 4 : 0;
}

static int step(Fmu *f, int k) { return f->do_step(f->c, k * 0.01, 0.01, fmi2True) > fmi2Warning ? 4 : 0; }

static int report(Fmu *f)
{
    char *gets = strdup(f->gets), *tok, *save = NULL;
    printf("OUT %s", f->name);
    for (tok = strtok_r(gets, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(tok, NULL, 10);
        fmi2Real v;
        if (f->get_real(f->c, &vr, 1, &v) > fmi2Warning)
            return 4;
        printf(" %u=%.17g", vr, v);
    }
    printf("\n");
    fflush(stdout);
    free(gets);
    return 0;
}

static void stop(Fmu *f)
{
    f->terminate(f->c);
    f->free_instance(f->c);
    f->c = NULL;
}

int main(int argc, char **argv)
{
    int sequential = 0, no_free = 0, steps = 10, n = 0, rc;
    Fmu fmus[64];
    memset(fmus, 0, sizeof fmus);
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--sequential")) sequential = 1;
        else if (!strcmp(argv[i], "--no-free")) no_free = 1;
        else if (!strcmp(argv[i], "--steps") && i + 1 < argc) steps = atoi(argv[++i]);
        else if (n < 64) {
            char *s = strdup(argv[i]);
            Fmu *f = &fmus[n++];
            f->binary = field(&s); f->uri = field(&s); f->guid = field(&s);
            f->name = field(&s); f->sets = field(&s); f->gets = field(&s);
        }
    }
    if (sequential) {
        for (int i = 0; i < n; i++) {
            if (!load(&fmus[i])) return 2;
            if ((rc = start(&fmus[i]))) return rc;
            for (int k = 0; k < steps; k++)
                if ((rc = step(&fmus[i], k))) return rc;
            if ((rc = report(&fmus[i]))) return rc;
            if (!no_free) stop(&fmus[i]);
        }
    } else {
        for (int i = 0; i < n; i++) {
            if (!load(&fmus[i])) return 2;
            if ((rc = start(&fmus[i]))) return rc;
        }
        for (int k = 0; k < steps; k++)
            for (int i = 0; i < n; i++)
                if ((rc = step(&fmus[i], k))) return rc;
        for (int i = 0; i < n; i++)
            if ((rc = report(&fmus[i]))) return rc;
        if (!no_free)
            for (int i = 0; i < n; i++) stop(&fmus[i]);
    }
    printf("DONE\n");
    return 0;
}
