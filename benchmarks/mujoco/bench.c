/* Peer benchmark: MuJoCo's C API computing what maglev's dynamics engines compute.
 *
 * Usage: bench MODEL.xml [--states N] [--runs K] [--seconds S] [--reps R] [--variant NAME]
 *                     [--check]
 *
 * Loads MODEL.xml, draws N pseudo-random states (default 64, as our criterion benchmarks) and,
 * for each variant below, times K runs (default 7) of a loop that visits all N states many
 * times over (as many as fit in about S seconds, default 0.25, or exactly R times), then
 * prints the best and the median run in nanoseconds per state. Every variant is timed on the
 * same states. --variant NAME times only that one (for callgrind: --reps fixes the work).
 *
 * What our engines compute for a state (Y, Yd): the dense mass matrix M(Y), the velocity terms
 * k(Y, Yd) and the applied forces g(Y, Yd) (gravity on every body, the joints' springs and
 * dampers, and in our benchmarks a force at every point). The MuJoCo calls that compute the
 * same things, in the order their inputs require (MuJoCo 3.3.0, mujoco.h):
 *
 *   mj_kinematics  body positions and orientations (xpos, xmat, xipos, ximat, site frames)
 *                  from qpos: the kinematics of the tree; needs only qpos.
 *   mj_comPos      the bodies' inertias (cinert) and the motion axes of the dofs (cdof) in
 *                  the frame at the subtree's centre of mass; needs mj_kinematics.
 *   mj_crb         composite rigid body algorithm: qM, the joint-space inertia M (MuJoCo's
 *                  sparse storage, nM entries); needs mj_comPos. (3.3.0 has no mj_makeM;
 *                  mj_crb is the step that fills qM. We do not call mj_factorM: our engines
 *                  do not factorise M either.)
 *   mj_comVel      body velocities (cvel) and the dofs' axis derivatives (cdof_dot) from
 *                  qvel; needs mj_comPos.
 *   mj_passive     qfrc_passive: the joints' springs (stiffness, springref) and dampers;
 *                  needs qpos, qvel (nothing else in these models: no tendons, no fluid,
 *                  no gravity compensation).
 *   mj_rne(m, d, 0, qfrc_bias)
 *                  recursive Newton-Euler with zero acceleration (flg_acc = 0): the bias
 *                  forces C(q, qd), Coriolis, centrifugal and gyroscopic terms together with
 *                  gravity; needs mj_comVel and mj_comPos.
 *
 * So -qfrc_bias + qfrc_passive is MuJoCo's g - k of our equations without the point forces,
 * and qM is M (in MuJoCo's coordinates: quaternion and body-frame angular velocity for the
 * free joint where ours are Cardan angles; the cost is what we compare).
 *
 * Variants:
 *   core              the six calls above (the headline figure);
 *   core_no_sites     the same with m->nsite set to 0 for the duration, so that
 *                     mj_kinematics skips the twelve point frames (what the sites cost);
 *   core+forces       core, then a force at every site, as our benchmarks put one at every
 *                     point: site i gets the body-axes force (1 + i, -2, 200 - i) N, turned
 *                     into world axes with its body's xmat and summed per body into a force
 *                     and a moment about the body's mass centre, then one mj_applyFT per
 *                     body into a generalised-force vector (what a careful user writes; the
 *                     xfrc_applied mechanism is applied only inside mj_forward's acceleration
 *                     stage, which computes much more);
 *   core+forces_each  the same with one mj_applyFT per site (the plain way);
 *   mj_forward        the whole forward dynamics for reference: everything above (without
 *                     the point forces) plus camera/light, tendons, transmission, the
 *                     factorisation of M, collision (no geoms here), constraints (none) and
 *                     the accelerations.
 *
 * Setting a state is part of every timed iteration: qpos and qvel are copied from the state
 * table into mjData (nq + nv doubles), as our engines read a state from memory.
 *
 * --check prints, instead of timing, M (dense, from mj_fullM), qfrc_bias, qfrc_passive and
 * qfrc_passive - qfrc_bias at one state chosen so that MuJoCo's coordinates coincide with
 * ours: identity orientation, angular velocity about z only (at alpha = beta = 0 the Cardan
 * rates are the body's angular velocity, and with alpha' = beta' = 0 their map has zero time
 * derivative), so that M and g - k can be compared entry by entry with `maglev dynamics`
 * (check.sh does that).
 *
 * Written for this project against the MuJoCo 3.3.0 headers shipped in the Python wheel.
 */

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <mujoco/mujoco.h>

/* 64-bit LCG, the same recurrence as our criterion benchmarks; uniform in [-1, 1). */
static uint64_t rng_state = 1;
static double next_uniform(void) {
  rng_state = rng_state * 6364136223846793005ULL + 1442695040888963407ULL;
  return (double)(rng_state >> 11) / (double)(1ULL << 53) * 2.0 - 1.0;
}

static double now_seconds(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* The quaternion (w, x, y, z) of R = Rz(gamma) Ry(beta) Rx(alpha). */
static void cardan_to_quat(double alpha, double beta, double gamma, double q[4]) {
  double ca = cos(alpha / 2), sa = sin(alpha / 2);
  double cb = cos(beta / 2), sb = sin(beta / 2);
  double cg = cos(gamma / 2), sg = sin(gamma / 2);
  q[0] = cg * cb * ca + sg * sb * sa;
  q[1] = cg * cb * sa - sg * sb * ca;
  q[2] = cg * sb * ca + sg * cb * sa;
  q[3] = sg * cb * ca - cg * sb * sa;
  double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (int i = 0; i < 4; i++) q[i] /= n;
}

typedef struct {
  const mjModel* m;
  mjData* d;
  int n_states;
  const double* qpos; /* n_states x nq */
  const double* qvel; /* n_states x nv */
  double* qfrc_points; /* nv: generalised forces of the point forces */
  double checksum;
} Bench;

static void set_state(Bench* b, int s) {
  memcpy(b->d->qpos, b->qpos + (size_t)s * b->m->nq, sizeof(double) * b->m->nq);
  memcpy(b->d->qvel, b->qvel + (size_t)s * b->m->nv, sizeof(double) * b->m->nv);
}

/* M, bias forces, passive forces: what our `equations` compute, without point forces. Not
 * inlined, so that callgrind can count it as one function (--toggle-collect=core). */
__attribute__((noinline)) static void core(const mjModel* m, mjData* d) {
  mj_kinematics(m, d);
  mj_comPos(m, d);
  mj_crb(m, d);
  mj_comVel(m, d);
  mj_passive(m, d);
  mj_rne(m, d, 0, d->qfrc_bias);
}

/* The body-axes force of site i, as our benchmarks' force on point i. */
static void site_force_world(const mjModel* m, const mjData* d, int i, double f[3]) {
  double fb[3] = {1.0 + i, -2.0, 200.0 - i};
  mju_mulMatVec(f, d->xmat + 9 * m->site_bodyid[i], fb, 3, 3);
}

/* Point forces summed per body into a force and a moment about the body's mass centre, one
 * mj_applyFT per body. Needs mj_kinematics (site_xpos, xmat, xipos). */
static void point_forces_per_body(const mjModel* m, mjData* d, double* qfrc) {
  mju_zero(qfrc, m->nv);
  double force[3], torque[3], f[3], r[3], rxf[3];
  int i = 0;
  while (i < m->nsite) {
    int body = m->site_bodyid[i];
    mju_zero3(force);
    mju_zero3(torque);
    /* sites of one body are consecutive (MuJoCo numbers them in tree order) */
    for (; i < m->nsite && m->site_bodyid[i] == body; i++) {
      site_force_world(m, d, i, f);
      mju_addTo3(force, f);
      mju_sub3(r, d->site_xpos + 3 * i, d->xipos + 3 * body);
      mju_cross(rxf, r, f);
      mju_addTo3(torque, rxf);
    }
    mj_applyFT(m, d, force, torque, d->xipos + 3 * body, body, qfrc);
  }
}

/* One mj_applyFT per site. */
static void point_forces_each(const mjModel* m, mjData* d, double* qfrc) {
  mju_zero(qfrc, m->nv);
  double f[3], zero[3] = {0, 0, 0};
  for (int i = 0; i < m->nsite; i++) {
    site_force_world(m, d, i, f);
    mj_applyFT(m, d, f, zero, d->site_xpos + 3 * i, m->site_bodyid[i], qfrc);
  }
}

enum Variant { CORE, CORE_NO_SITES, CORE_FORCES, CORE_FORCES_EACH, FORWARD, N_VARIANTS };
static const char* variant_names[N_VARIANTS] = {"core", "core_no_sites", "core+forces",
                                                "core+forces_each", "mj_forward"};

/* Visits every state `reps` times; returns the elapsed seconds. Not inlined, so that
 * callgrind can count one variant's work (--toggle-collect=run --reps R --variant NAME). */
__attribute__((noinline)) static double run(Bench* b, enum Variant v, long reps) {
  const mjModel* m = b->m;
  mjData* d = b->d;
  double t0 = now_seconds();
  for (long r = 0; r < reps; r++) {
    for (int s = 0; s < b->n_states; s++) {
      set_state(b, s);
      switch (v) {
        case CORE:
        case CORE_NO_SITES:
          core(m, d);
          break;
        case CORE_FORCES:
          core(m, d);
          point_forces_per_body(m, d, b->qfrc_points);
          break;
        case CORE_FORCES_EACH:
          core(m, d);
          point_forces_each(m, d, b->qfrc_points);
          break;
        case FORWARD:
          mj_forward(m, d);
          break;
        default:
          break;
      }
    }
  }
  double elapsed = now_seconds() - t0;
  /* read the outputs once, so that the figures printed depend on them */
  b->checksum += d->qM[0] + d->qfrc_bias[m->nv - 1] + d->qfrc_passive[m->nv - 1] +
                 b->qfrc_points[0];
  return elapsed;
}

static int compare_doubles(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

static void check(const mjModel* m, mjData* d) {
  /* Y = [0.3, -0.2, 0.1, 0, 0, 0, q_j = 0.01 (j + 1)],
   * Yd = [0.4, -0.3, 0.2, 0, 0, 0.5, q_j' = 0.1 (j + 1)] */
  double qpos[64], qvel[64];
  int nq = m->nq, nv = m->nv;
  if (nq > 64 || nv > 64) {
    fprintf(stderr, "check: model too large\n");
    exit(1);
  }
  double pos[3] = {0.3, -0.2, 0.1}, vel[6] = {0.4, -0.3, 0.2, 0.0, 0.0, 0.5};
  memcpy(qpos, pos, sizeof pos);
  qpos[3] = 1.0;
  qpos[4] = qpos[5] = qpos[6] = 0.0;
  memcpy(qvel, vel, sizeof vel);
  for (int j = 0; j < nq - 7; j++) qpos[7 + j] = 0.01 * (j + 1);
  for (int j = 0; j < nv - 6; j++) qvel[6 + j] = 0.1 * (j + 1);
  memcpy(d->qpos, qpos, sizeof(double) * nq);
  memcpy(d->qvel, qvel, sizeof(double) * nv);
  core(m, d);
  double* full = malloc(sizeof(double) * nv * nv);
  mj_fullM(m, full, d->qM);
  printf("{\n  \"Y\": [");
  for (int i = 0; i < nv; i++) printf("%s%.17g", i ? ", " : "", i < 3 ? qpos[i] : i < 6 ? 0.0 : qpos[i + 1]);
  printf("],\n  \"Yd\": [");
  for (int i = 0; i < nv; i++) printf("%s%.17g", i ? ", " : "", qvel[i]);
  printf("],\n  \"mass_matrix\": [");
  for (int i = 0; i < nv; i++) {
    printf("%s\n    [", i ? "," : "");
    for (int j = 0; j < nv; j++) printf("%s%.17g", j ? ", " : "", full[i * nv + j]);
    printf("]");
  }
  printf("],\n  \"qfrc_bias\": [");
  for (int i = 0; i < nv; i++) printf("%s%.17g", i ? ", " : "", d->qfrc_bias[i]);
  printf("],\n  \"qfrc_passive\": [");
  for (int i = 0; i < nv; i++) printf("%s%.17g", i ? ", " : "", d->qfrc_passive[i]);
  printf("],\n  \"g_minus_k\": [");
  for (int i = 0; i < nv; i++)
    printf("%s%.17g", i ? ", " : "", d->qfrc_passive[i] - d->qfrc_bias[i]);
  printf("]\n}\n");
  free(full);
}

int main(int argc, char** argv) {
  const char* path = NULL;
  int n_states = 64, n_runs = 7, do_check = 0;
  long fixed_reps = 0;
  const char* only = NULL;
  double seconds = 0.25;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--states") && i + 1 < argc) n_states = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--runs") && i + 1 < argc) n_runs = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--seconds") && i + 1 < argc) seconds = atof(argv[++i]);
    else if (!strcmp(argv[i], "--reps") && i + 1 < argc) fixed_reps = atol(argv[++i]);
    else if (!strcmp(argv[i], "--variant") && i + 1 < argc) only = argv[++i];
    else if (!strcmp(argv[i], "--check")) do_check = 1;
    else if (argv[i][0] != '-' && !path) path = argv[i];
    else {
      fprintf(stderr, "usage: %s MODEL.xml [--states N] [--runs K] [--seconds S] [--reps R] "
              "[--variant NAME] [--check]\n",
              argv[0]);
      return 2;
    }
  }
  if (!path || n_states < 1 || n_runs < 1 || !(seconds > 0) || fixed_reps < 0) {
    fprintf(stderr, "usage: %s MODEL.xml [--states N] [--runs K] [--seconds S] [--reps R] "
              "[--variant NAME] [--check]\n",
            argv[0]);
    return 2;
  }
  if (mj_version() != mjVERSION_HEADER) {
    fprintf(stderr, "MuJoCo library %d does not match the headers %d\n", mj_version(),
            mjVERSION_HEADER);
    return 1;
  }
  char error[1000] = "";
  mjModel* m = mj_loadXML(path, NULL, error, sizeof error);
  if (!m) {
    fprintf(stderr, "%s: %s\n", path, error);
    return 1;
  }
  mjData* d = mj_makeData(m);
  if (do_check) {
    check(m, d);
    mj_deleteData(d);
    mj_deleteModel(m);
    return 0;
  }

  /* States: the free joint at a random position (+-2 m) and Cardan angles of +-0.05 rad as
   * our benchmarks draw them, turned into a unit quaternion; slide joints within +-0.05 m
   * (about three static deflections); every rate uniform in +-1 (m/s, rad/s). */
  double* qpos = malloc(sizeof(double) * n_states * m->nq);
  double* qvel = malloc(sizeof(double) * n_states * m->nv);
  for (int s = 0; s < n_states; s++) {
    double* q = qpos + (size_t)s * m->nq;
    for (int i = 0; i < 3; i++) q[i] = 2.0 * next_uniform();
    double a = 0.05 * next_uniform(), b = 0.05 * next_uniform(), g = 0.05 * next_uniform();
    cardan_to_quat(a, b, g, q + 3);
    for (int i = 7; i < m->nq; i++) q[i] = 0.05 * next_uniform();
    for (int i = 0; i < m->nv; i++) qvel[(size_t)s * m->nv + i] = next_uniform();
  }
  double* qfrc_points = calloc(m->nv, sizeof(double));
  Bench bench = {m, d, n_states, qpos, qvel, qfrc_points, 0.0};

  printf("%s: MuJoCo %s, nq = %d, nv = %d, nbody = %d (world included), nsite = %d, nM = %d\n",
         path, mj_versionString(), m->nq, m->nv, m->nbody, m->nsite, m->nM);
  if (fixed_reps)
    printf("%d states, %d runs of %ld repetitions per variant; ns per state\n", n_states,
           n_runs, fixed_reps);
  else
    printf("%d states, %d runs of about %.2f s per variant; ns per state\n", n_states, n_runs,
           seconds);
  printf("%-18s %10s %10s %12s\n", "variant", "best", "median", "states/run");
  double* times = malloc(sizeof(double) * n_runs);
  int nsite = m->nsite;
  int found = 0;
  for (int v = 0; v < N_VARIANTS; v++) {
    if (only && strcmp(only, variant_names[v])) continue;
    found = 1;
    if (v == CORE_NO_SITES) m->nsite = 0; /* mj_kinematics then skips the sites */
    /* calibrate: repetitions that take about `seconds` */
    long reps = fixed_reps ? fixed_reps : 1;
    while (!fixed_reps) {
      double t = run(&bench, (enum Variant)v, reps);
      if (t > 0.02) {
        reps = (long)(reps * seconds / t) + 1;
        break;
      }
      reps *= 4;
    }
    for (int k = 0; k < n_runs; k++) {
      times[k] = run(&bench, (enum Variant)v, reps) / ((double)reps * n_states) * 1e9;
    }
    m->nsite = nsite;
    qsort(times, n_runs, sizeof(double), compare_doubles);
    printf("%-18s %10.1f %10.1f %12ld\n", variant_names[v], times[0], times[n_runs / 2],
           reps * n_states);
  }
  if (!found) {
    fprintf(stderr, "no variant named %s\n", only);
    return 2;
  }
  printf("(checksum %.6g)\n", bench.checksum);
  free(times);
  free(qfrc_points);
  free(qpos);
  free(qvel);
  mj_deleteData(d);
  mj_deleteModel(m);
  return 0;
}
