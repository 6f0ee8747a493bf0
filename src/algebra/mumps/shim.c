/* The MPI side of flowlqr's MUMPS back end (feature `mumps`).
 *
 * Rank 0 runs the algorithms and drives MUMPS; every other rank runs
 * `flq_worker`, which takes part in the collective MUMPS calls rank 0
 * announces and nothing else. A call is announced by one MPI_Bcast of a
 * `Cmd` (what to do, on which instance, with which ICNTL and out-of-core
 * directory), after which all ranks call dmumps_c / zmumps_c on their copy of
 * the instance. The matrix, right-hand sides and solutions live on rank 0
 * only (centralized input, ICNTL(18) = 0, ICNTL(20) = ICNTL(21) = 0).
 *
 * This file is glue compiled against the installed MUMPS headers (so the
 * structure layout is the library's own, whatever its version); the logic
 * is in src/algebra/mumps.rs. All calls on rank 0 are serialized by the
 * Rust side (one lock), so MPI needs MPI_THREAD_SERIALIZED.
 */
#include <mpi.h>
#include <dmumps_c.h>
#include <zmumps_c.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum { OP_QUIT = 0, OP_NEW = 1, OP_JOB = 2, OP_FREE = 3 };

typedef struct {
    int op;
    int id;
    int complex;
    int job;
    int icntl[60];
    double cntl[15];
    char ooc[256];
} Cmd;

typedef struct {
    int complex;
    void *s; /* DMUMPS_STRUC_C* or ZMUMPS_STRUC_C* */
} Slot;

static Slot *slots = NULL;
static int nslots = 0;

static Slot *slot(int id) {
    if (id >= nslots) {
        int n = nslots ? nslots : 16;
        while (n <= id) n *= 2;
        slots = realloc(slots, (size_t)n * sizeof(Slot));
        memset(slots + nslots, 0, (size_t)(n - nslots) * sizeof(Slot));
        nslots = n;
    }
    return &slots[id];
}

#define D(s) ((DMUMPS_STRUC_C *)(s))
#define Z(s) ((ZMUMPS_STRUC_C *)(s))

/* The announcement of a call: a nonblocking broadcast waited for with a
 * backoff, so that a rank waiting for rank 0 (which runs the algorithm
 * between calls) sleeps instead of spinning on a core rank 0 needs: first
 * polls, then sleeps growing from 20 us to 1 ms. */
static void broadcast(Cmd *c) {
    MPI_Request req;
    int done = 0;
    long pause_ns = 20000;
    int polls = 0;
    MPI_Ibcast(c, (int)sizeof(Cmd), MPI_BYTE, 0, MPI_COMM_WORLD, &req);
    for (;;) {
        MPI_Test(&req, &done, MPI_STATUS_IGNORE);
        if (done) break;
        if (++polls < 200) continue;
        struct timespec ts = {0, pause_ns};
        nanosleep(&ts, NULL);
        if (pause_ns < 1000000) pause_ns *= 2;
    }
}

/* Run one command on this rank; returns INFOG(1) (0 for QUIT/FREE). */
static int execute(const Cmd *c) {
    Slot *sl = slot(c->id);
    switch (c->op) {
    case OP_NEW: {
        sl->complex = c->complex;
        if (c->complex) {
            ZMUMPS_STRUC_C *z = calloc(1, sizeof(ZMUMPS_STRUC_C));
            z->par = 1; z->sym = 0; z->job = -1;
            z->comm_fortran = (MUMPS_INT)MPI_Comm_c2f(MPI_COMM_WORLD);
            zmumps_c(z);
            sl->s = z;
            return z->infog[0];
        } else {
            DMUMPS_STRUC_C *d = calloc(1, sizeof(DMUMPS_STRUC_C));
            d->par = 1; d->sym = 0; d->job = -1;
            d->comm_fortran = (MUMPS_INT)MPI_Comm_c2f(MPI_COMM_WORLD);
            dmumps_c(d);
            sl->s = d;
            return d->infog[0];
        }
    }
    case OP_JOB:
        if (sl->complex) {
            ZMUMPS_STRUC_C *z = Z(sl->s);
            memcpy(z->icntl, c->icntl, sizeof(z->icntl));
            memcpy(z->cntl, c->cntl, sizeof(z->cntl));
            memcpy(z->ooc_tmpdir, c->ooc, sizeof(c->ooc));
            z->job = c->job;
            zmumps_c(z);
            return z->infog[0];
        } else {
            DMUMPS_STRUC_C *d = D(sl->s);
            memcpy(d->icntl, c->icntl, sizeof(d->icntl));
            memcpy(d->cntl, c->cntl, sizeof(d->cntl));
            memcpy(d->ooc_tmpdir, c->ooc, sizeof(c->ooc));
            d->job = c->job;
            dmumps_c(d);
            return d->infog[0];
        }
    case OP_FREE:
        if (sl->s) {
            if (sl->complex) { Z(sl->s)->job = -2; zmumps_c(Z(sl->s)); }
            else { D(sl->s)->job = -2; dmumps_c(D(sl->s)); }
            free(sl->s);
            sl->s = NULL;
        }
        return 0;
    }
    return 0;
}

int flq_mpi_init(int *rank, int *size) {
    int provided = 0, flag = 0;
    MPI_Initialized(&flag);
    if (!flag && MPI_Init_thread(NULL, NULL, MPI_THREAD_SERIALIZED, &provided) != MPI_SUCCESS)
        return -1;
    MPI_Comm_rank(MPI_COMM_WORLD, rank);
    MPI_Comm_size(MPI_COMM_WORLD, size);
    return provided;
}

void flq_mpi_finalize(void) {
    int flag = 0;
    MPI_Finalized(&flag);
    if (!flag) MPI_Finalize();
}

void flq_mpi_abort(int code) { MPI_Abort(MPI_COMM_WORLD, code); }

/* Every rank but 0: take part in the calls rank 0 announces until it quits. */
void flq_worker(void) {
    Cmd c;
    for (;;) {
        broadcast(&c);
        if (c.op == OP_QUIT) break;
        execute(&c);
    }
}

/* Rank 0: tell the other ranks to stop. */
void flq_quit(void) {
    Cmd c;
    memset(&c, 0, sizeof c);
    c.op = OP_QUIT;
    broadcast(&c);
}

/* Rank 0: a new instance on all ranks; returns INFOG(1). */
int flq_new(int id, int complex) {
    Cmd c;
    memset(&c, 0, sizeof c);
    c.op = OP_NEW; c.id = id; c.complex = complex;
    broadcast(&c);
    return execute(&c);
}

void flq_free(int id) {
    Cmd c;
    memset(&c, 0, sizeof c);
    c.op = OP_FREE; c.id = id;
    broadcast(&c);
    execute(&c);
}

/* Rank 0: the instance's current ICNTL and CNTL (after its initialization). */
void flq_get_control(int id, int *icntl, double *cntl) {
    Slot *sl = slot(id);
    if (sl->complex) { memcpy(icntl, Z(sl->s)->icntl, 60 * sizeof(int)); memcpy(cntl, Z(sl->s)->cntl, 15 * sizeof(double)); }
    else { memcpy(icntl, D(sl->s)->icntl, 60 * sizeof(int)); memcpy(cntl, D(sl->s)->cntl, 15 * sizeof(double)); }
}

/* Rank 0: run JOB on all ranks with these controls; returns INFOG(1). */
int flq_job(int id, int job, const int *icntl, const double *cntl, const char *ooc) {
    Cmd c;
    memset(&c, 0, sizeof c);
    c.op = OP_JOB; c.id = id; c.job = job;
    memcpy(c.icntl, icntl, sizeof c.icntl);
    memcpy(c.cntl, cntl, sizeof c.cntl);
    if (ooc) strncpy(c.ooc, ooc, sizeof c.ooc - 1);
    broadcast(&c);
    return execute(&c);
}

/* Rank 0: the centralized matrix (1-based coordinates; values interleaved
 * re, im when complex) and ordering (NULL: none given). The arrays must live
 * until the next call that uses them. */
void flq_set_matrix(int id, int n, long long nnz, int *irn, int *jcn, double *a, int *perm_in) {
    Slot *sl = slot(id);
    if (sl->complex) {
        ZMUMPS_STRUC_C *z = Z(sl->s);
        z->n = n; z->nnz = nnz; z->irn = irn; z->jcn = jcn;
        z->a = (ZMUMPS_COMPLEX *)a; z->perm_in = perm_in;
    } else {
        DMUMPS_STRUC_C *d = D(sl->s);
        d->n = n; d->nnz = nnz; d->irn = irn; d->jcn = jcn; d->a = a; d->perm_in = perm_in;
    }
}

/* Rank 0: a dense right-hand side block (column-major, leading dimension n). */
void flq_set_rhs(int id, double *rhs, int nrhs, int lrhs) {
    Slot *sl = slot(id);
    if (sl->complex) { Z(sl->s)->rhs = (ZMUMPS_COMPLEX *)rhs; Z(sl->s)->nrhs = nrhs; Z(sl->s)->lrhs = lrhs; }
    else { D(sl->s)->rhs = rhs; D(sl->s)->nrhs = nrhs; D(sl->s)->lrhs = lrhs; }
}

/* Rank 0: INFO, INFOG (80 each), RINFOG (40). */
void flq_get_info(int id, int *info, int *infog, double *rinfog) {
    Slot *sl = slot(id);
    if (sl->complex) {
        memcpy(info, Z(sl->s)->info, 80 * sizeof(int)); memcpy(infog, Z(sl->s)->infog, 80 * sizeof(int));
        memcpy(rinfog, Z(sl->s)->rinfog, 40 * sizeof(double));
    } else {
        memcpy(info, D(sl->s)->info, 80 * sizeof(int)); memcpy(infog, D(sl->s)->infog, 80 * sizeof(int));
        memcpy(rinfog, D(sl->s)->rinfog, 40 * sizeof(double));
    }
}

/* Rank 0: the symmetric permutation MUMPS chose at analysis (n entries, 1-based). */
int flq_get_sym_perm(int id, int n, int *out) {
    Slot *sl = slot(id);
    const MUMPS_INT *p = sl->complex ? Z(sl->s)->sym_perm : D(sl->s)->sym_perm;
    if (!p) return -1;
    memcpy(out, p, (size_t)n * sizeof(int));
    return 0;
}

/* Rank 0: the library's version string. */
void flq_version(int id, char *out, int len) {
    Slot *sl = slot(id);
    const char *v = sl->complex ? Z(sl->s)->version_number : D(sl->s)->version_number;
    strncpy(out, v, (size_t)len - 1);
    out[len - 1] = 0;
}

int flq_int_size(void) { return (int)sizeof(MUMPS_INT); }
