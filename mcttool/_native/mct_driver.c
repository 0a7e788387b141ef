/*
 * Integration drivers around the generated plant functions (hand-written, not generated).
 *
 * Compiled together with one generated file, selected by a macro:
 *   -DMCT_LUMPED      with generated/mct_lumped.c        (37 states, stiff cable nodes)
 *   -DMCT_QS          with generated/mct_quasi_static.c  (13 states + Newton on the node balance)
 *
 * The whole inner loop runs here so that Python pays one call per control interval:
 *   RK4 with fixed sub-steps (both variants) and, for the lumped cable, the linearly implicit
 *   two-stage Rosenbrock-W method ROS2 (Verwer et al. 1999, gamma = 1 + 1/sqrt(2)), L-stable and
 *   of order 2 for any approximation W of the Jacobian, so the Jacobian is evaluated once per
 *   call and its LU reused by every sub-step.
 *
 * The *_w / *_env entry points integrate the water-input form of the plant (generated
 * mct_<v>_fw): at every stage the driver evaluates the load points' NED positions
 * (mct_<v>_load_points), the current profile at their depths and the linear wave kinematics at
 * their positions and the stage time (see "ocean environment" below), and passes the water
 * velocities (and accelerations) to the generated code.
 */
#include <math.h>
#include <string.h>

#if defined(MCT_LUMPED)
#include "mct_lumped.h"
#define NX MCT_LUMPED_NX
#define NP MCT_LUMPED_NP
#define NY MCT_LUMPED_NY
#define NW MCT_LUMPED_NW
#define NLP MCT_LUMPED_NLP
#define NSTRIP MCT_LUMPED_NSTRIP
#define LP_MAIN MCT_LUMPED_LP_MAIN
#define LP_VBC MCT_LUMPED_LP_VBC
#define LP_CABLE MCT_LUMPED_LP_CABLE
#define W_GRAD MCT_LUMPED_W_GRAD
#define W_ACC MCT_LUMPED_W_ACC
#elif defined(MCT_QS)
#include "mct_quasi_static.h"
#define NX MCT_QUASI_STATIC_NX
#define NN MCT_QUASI_STATIC_NN
#define NP MCT_QUASI_STATIC_NP
#define NY MCT_QUASI_STATIC_NY
#define NW MCT_QUASI_STATIC_NW
#define NLP MCT_QUASI_STATIC_NLP
#define NSTRIP MCT_QUASI_STATIC_NSTRIP
#define LP_MAIN MCT_QUASI_STATIC_LP_MAIN
#define LP_VBC MCT_QUASI_STATIC_LP_VBC
#define LP_CABLE MCT_QUASI_STATIC_LP_CABLE
#define W_GRAD MCT_QUASI_STATIC_W_GRAD
#define W_ACC MCT_QUASI_STATIC_W_ACC
#else
#error "define MCT_LUMPED or MCT_QS"
#endif

/* ---- dense LU with partial pivoting (row-major, n <= 64) ---------------------------------- */
static int lu_factor(double *A, int n, int *piv) {
    for (int k = 0; k < n; ++k) {
        int p = k;
        double best = fabs(A[n * k + k]);
        for (int i = k + 1; i < n; ++i)
            if (fabs(A[n * i + k]) > best) { best = fabs(A[n * i + k]); p = i; }
        piv[k] = p;
        if (best == 0.0) return -1;
        if (p != k)
            for (int j = 0; j < n; ++j) { double t = A[n * k + j]; A[n * k + j] = A[n * p + j]; A[n * p + j] = t; }
        for (int i = k + 1; i < n; ++i) {
            double l = A[n * i + k] /= A[n * k + k];
            if (l != 0.0)
                for (int j = k + 1; j < n; ++j) A[n * i + j] -= l * A[n * k + j];
        }
    }
    return 0;
}

static void lu_solve(const double *A, int n, const int *piv, double *b) {
    /* rows were swapped whole during the factorisation (P A = L U): permute b first */
    for (int k = 0; k < n; ++k)
        if (piv[k] != k) { double t = b[k]; b[k] = b[piv[k]]; b[piv[k]] = t; }
    for (int k = 0; k < n; ++k)
        for (int i = k + 1; i < n; ++i) b[i] -= A[n * i + k] * b[k];
    for (int k = n - 1; k >= 0; --k) {
        double s = b[k];
        for (int j = k + 1; j < n; ++j) s -= A[n * k + j] * b[j];
        b[k] = s / A[n * k + k];
    }
}

static int all_finite(const double *v, int n) {
    for (int i = 0; i < n; ++i) if (!isfinite(v[i])) return 0;
    return 1;
}


/* ---- ocean environment: current profile + linear directional waves ---------------------- */
/* The environment is one flat array, written by mcttool.plant.environment (pack()):
 *   [0] nz  [1] nf  [2] nd  [3] h  [4] waves on the cable nodes (0/1)  [5] accelerations (0/1)
 *   [ENV_HDR ..]  depth[nz] vN[nz] vE[nz] vD[nz]      profile table, depth increasing (m, m/s)
 *   then per frequency i: k, omega, q = exp(-2 k h), sum_j a_ij       (1/m, rad/s, 1, m/s)
 *   then per component (i, j), frequency-major: a, cos(theta), sin(theta), phase
 * a = A g k / (omega (1 + q)), so that with E = exp(-k Z) (Z the depth, clamped to [0, h])
 *   cosh k(h-Z) / cosh kh * A g k / omega = a (E + q / E),   sinh k(h-Z) / cosh kh * ... = a (E - q / E);
 * with psi = k (X cos theta + Y sin theta) - omega t + phase (surface elevation A sin psi):
 *   V_N, V_E = a (E + q/E) sin psi (cos theta, sin theta),  V_D = a (E - q/E) cos psi,
 *   dV/dt = -omega a (E + q/E) cos psi (cos, sin), +omega a (E - q/E) sin psi;
 *   dV/dZ = -k a (E - q/E) sin psi (cos, sin), -k a (E + q/E) cos psi.
 * The profile is interpolated linearly in depth per NED component and held constant outside
 * the table. A frequency whose largest velocity contribution sum_j a_ij max(E + q/E) over the
 * points is below WAVE_SKIP is skipped (it changes no velocity by more than that). */
#define ENV_HDR 8
#define WAVE_SKIP 1e-13

typedef struct {
    int nz, nf, nd, on_cable, accel;
    double h;
    const double *z, *vn, *ve, *vd, *fr, *cp;
} env_t;

static void env_unpack(const double *env, env_t *E) {
    E->nz = (int)env[0]; E->nf = (int)env[1]; E->nd = (int)env[2];
    E->h = env[3]; E->on_cable = env[4] != 0.0; E->accel = env[5] != 0.0;
    E->z = env + ENV_HDR; E->vn = E->z + E->nz; E->ve = E->vn + E->nz; E->vd = E->ve + E->nz;
    E->fr = E->vd + E->nz; E->cp = E->fr + 4 * E->nf;
}

/* Current (NED) at depth Z and its vertical gradient (zero outside the table). */
static void profile_at(const env_t *E, double Z, double *v, double *dvdz) {
    const double *z = E->z;
    int n = E->nz;
    double g[3] = {0.0, 0.0, 0.0};
    if (n == 1 || Z <= z[0]) { v[0] = E->vn[0]; v[1] = E->ve[0]; v[2] = E->vd[0]; }
    else if (Z >= z[n - 1]) { v[0] = E->vn[n - 1]; v[1] = E->ve[n - 1]; v[2] = E->vd[n - 1]; }
    else {
        int lo = 0, hi = n - 1;
        while (hi - lo > 1) { int mid = (lo + hi) / 2; if (z[mid] <= Z) lo = mid; else hi = mid; }
        double dz = z[hi] - z[lo], s = (Z - z[lo]) / dz;
        const double *c[3] = {E->vn, E->ve, E->vd};
        for (int k = 0; k < 3; ++k) {
            g[k] = (c[k][hi] - c[k][lo]) / dz;
            v[k] = c[k][lo] + s * (c[k][hi] - c[k][lo]);
        }
    }
    if (dvdz) { dvdz[0] = g[0]; dvdz[1] = g[1]; dvdz[2] = g[2]; }
}

/* Wave velocity (and acceleration, and for one point the vertical gradient) added at the npts
   points P0 + m dP, m = 0..npts-1 (a straight, equally spaced line: the phase and the depth
   factor of point m follow from point 0's by m multiplications). vel/acc: 3 per point. */
static void waves_line(const env_t *E, double t, const double *P0, const double *dP, int npts,
                       double *vel, double *acc, double *grad) {
    double Em[NLP], Qm[NLP];
    double Zl = P0[2] + (npts - 1) * dP[2];
    if (npts > 1 && (P0[2] < 0.0 || P0[2] > E->h || Zl < 0.0 || Zl > E->h)) {
        for (int m = 0; m < npts; ++m) {        /* clamping breaks the line: point by point */
            double Pm[3] = {P0[0] + m * dP[0], P0[1] + m * dP[1], P0[2] + m * dP[2]};
            waves_line(E, t, Pm, dP, 1, vel + 3 * m, acc ? acc + 3 * m : NULL, NULL);
        }
        return;
    }
    double Z0 = fmin(fmax(P0[2], 0.0), E->h);
    for (int i = 0; i < E->nf; ++i) {
        const double *f = E->fr + 4 * i;
        double k = f[0], om = f[1], q = f[2];
        double E0 = exp(-k * Z0), dE = (npts > 1) ? exp(-k * dP[2]) : 1.0;
        double Emax = 0.0, e = E0;
        for (int m = 0; m < npts; ++m) {
            Em[m] = e; Qm[m] = q / e;
            if (e + Qm[m] > Emax) Emax = e + Qm[m];
            e *= dE;
        }
        if (f[3] * Emax < WAVE_SKIP) continue;
        for (int j = 0; j < E->nd; ++j) {
            const double *c = E->cp + 4 * (i * E->nd + j);
            double a = c[0], ct = c[1], st = c[2];
            double sn = sin(k * (P0[0] * ct + P0[1] * st) - om * t + c[3]);
            double cs = cos(k * (P0[0] * ct + P0[1] * st) - om * t + c[3]);
            double dpsi = k * (dP[0] * ct + dP[1] * st);
            double ds = (npts > 1) ? sin(dpsi) : 0.0, dc = (npts > 1) ? cos(dpsi) : 1.0;
            for (int m = 0; m < npts; ++m) {
                double Ch = a * (Em[m] + Qm[m]), Sh = a * (Em[m] - Qm[m]);
                double hor = Ch * sn;
                vel[3 * m] += hor * ct; vel[3 * m + 1] += hor * st; vel[3 * m + 2] += Sh * cs;
                if (acc) {
                    double ha = -om * Ch * cs;
                    acc[3 * m] += ha * ct; acc[3 * m + 1] += ha * st; acc[3 * m + 2] += om * Sh * sn;
                }
                if (grad) {
                    double hg = -k * Sh * sn;
                    grad[0] += hg * ct; grad[1] += hg * st; grad[2] += -k * Ch * cs;
                }
                double sn1 = sn * dc + cs * ds;
                cs = cs * dc - sn * ds;
                sn = sn1;
            }
        }
    }
}

/* Water velocities of the hull (rotor + stations) part of w at time t from the load points P. */
static void fill_body(const env_t *E, const double *P, double t, double *w) {
    for (int k = 0; k < LP_CABLE; ++k) profile_at(E, P[3 * k + 2], w + 3 * k, k == 0 ? w + W_GRAD : NULL);
    for (int k = W_ACC; k < NW; ++k) w[k] = 0.0;
    if (E->nf == 0) return;
    double zero[3] = {0.0, 0.0, 0.0};
    waves_line(E, t, P, zero, 1, w, NULL, w + W_GRAD);
    for (int b = 0; b < 2; ++b) {
        int first = b ? LP_VBC : LP_MAIN;
        const double *P0 = P + 3 * first;
        double dP[3] = {P0[3] - P0[0], P0[4] - P0[1], P0[5] - P0[2]};
        waves_line(E, t, P0, dP, NSTRIP, w + 3 * first,
                   E->accel ? w + W_ACC + 3 * NSTRIP * b : NULL, NULL);
    }
}

/* Water velocities at the cable nodes (waves only if the environment says so). */
static void fill_cable(const env_t *E, const double *P, double t, double *w) {
    double zero[3] = {0.0, 0.0, 0.0};
    for (int k = LP_CABLE; k < NLP; ++k) {
        profile_at(E, P[3 * k + 2], w + 3 * k, NULL);
        if (E->on_cable && E->nf > 0) waves_line(E, t, P + 3 * k, zero, 1, w + 3 * k, NULL, NULL);
    }
}

/* Wave kinematics alone at npts arbitrary points (tests): vel, acc, grad 3 per point. */
int mct_env_waves(const double *env, double t, const double *P, int npts, double *vel,
                  double *acc, double *grad) {
    env_t E;
    env_unpack(env, &E);
    double zero[3] = {0.0, 0.0, 0.0};
    for (int m = 0; m < 3 * npts; ++m) vel[m] = acc[m] = grad[m] = 0.0;
    for (int m = 0; m < npts; ++m)
        waves_line(&E, t, P + 3 * m, zero, 1, vel + 3 * m, acc + 3 * m, grad + 3 * m);
    return 0;
}

/* The same along an equally spaced line (tests of the recurrence). */
int mct_env_waves_line(const double *env, double t, const double *P0, const double *dP,
                       int npts, double *vel, double *acc) {
    env_t E;
    env_unpack(env, &E);
    if (npts > NLP) return -5;
    for (int m = 0; m < 3 * npts; ++m) vel[m] = acc[m] = 0.0;
    waves_line(&E, t, P0, dP, npts, vel, acc, NULL);
    return 0;
}

#if defined(MCT_QS)
/* ---- quasi-static cable: Newton on the interior nodes' force balance ---------------------- */
/* n holds the warm start on entry and the solution on exit. Returns the iterations used
   (>= 0) or -1 (singular), -2 (not converged), -3 (non-finite). */
int mct_qs_solve_nodes(const double *x, const double *e, const double *p, double *n,
                       double tol, int maxit) {
    double r[NN], r_n[NN * NN], r_x[NN * NX], r_e[NN * 3];
    int piv[NN];
    if (maxit == 0) return 0;   /* cable load switched off: the nodes do not matter */
    for (int it = 0; it <= maxit; ++it) {
        /* the residual alone first: with a warm start it is usually converged already */
        mct_quasi_static_residual_value(x, n, e, p, r);
        if (!all_finite(r, NN)) return -3;
        double rmax = 0.0;
        for (int i = 0; i < NN; ++i) if (fabs(r[i]) > rmax) rmax = fabs(r[i]);
        if (rmax <= tol) return it;
        if (it == maxit) break;
        mct_quasi_static_residual(x, n, e, p, r, r_n, r_x, r_e);
        if (lu_factor(r_n, NN, piv)) return -1;
        lu_solve(r_n, NN, piv, r);
        for (int i = 0; i < NN; ++i) n[i] -= r[i];
    }
    return -2;
}

int mct_qs_f(const double *x, double *n, const double *u, const double *e, const double *p,
             double tol, int maxit, double *xdot) {
    int it = mct_qs_solve_nodes(x, e, p, n, tol, maxit);
    if (it < 0) return it;
    if (mct_quasi_static_f(x, n, u, e, p, xdot)) return -4;
    return 0;
}

/* 13-state Jacobians with the nodes condensed by the implicit-function theorem:
   dn/dv = -r_n^-1 r_v, df/dv = f_v + f_n dn/dv for v in {x, e}. */
int mct_qs_jac(const double *x, double *n, const double *u, const double *e, const double *p,
               double tol, int maxit, double *xdot, double *A, double *B, double *E) {
    int it = mct_qs_solve_nodes(x, e, p, n, tol, maxit);
    if (it < 0) return it;
    double f_n[NX * NN], r[NN], r_n[NN * NN], r_x[NN * NX], r_e[NN * 3], col[NN];
    int piv[NN];
    if (mct_quasi_static_jac(x, n, u, e, p, xdot, A, B, E, f_n)) return -4;
    mct_quasi_static_residual(x, n, e, p, r, r_n, r_x, r_e);
    if (lu_factor(r_n, NN, piv)) return -1;
    for (int j = 0; j < NX + 3; ++j) {
        for (int i = 0; i < NN; ++i) col[i] = (j < NX) ? r_x[i * NX + j] : r_e[i * 3 + (j - NX)];
        lu_solve(r_n, NN, piv, col);                      /* col = r_n^-1 r_v[:, j] */
        for (int i = 0; i < NX; ++i) {
            double s = 0.0;
            for (int k = 0; k < NN; ++k) s += f_n[i * NN + k] * col[k];
            if (j < NX) A[i * NX + j] -= s; else E[i * 3 + (j - NX)] -= s;
        }
    }
    return 0;
}

/* RK4 over nsub sub-steps of h = dt/nsub; the node warm start is carried along. */
int mct_qs_rk4(double *x, double *n, const double *u, const double *e, const double *p,
               double dt, int nsub, double tol, int maxit) {
    double k1[NX], k2[NX], k3[NX], k4[NX], xt[NX], n0[NN];
    double h = dt / nsub;
    for (int s = 0; s < nsub; ++s) {
        int rc;
        memcpy(n0, n, sizeof n0);
        if ((rc = mct_qs_f(x, n, u, e, p, tol, maxit, k1))) return rc;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + 0.5 * h * k1[i];
        if ((rc = mct_qs_f(xt, n, u, e, p, tol, maxit, k2))) return rc;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + 0.5 * h * k2[i];
        if ((rc = mct_qs_f(xt, n, u, e, p, tol, maxit, k3))) return rc;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + h * k3[i];
        if ((rc = mct_qs_f(xt, n, u, e, p, tol, maxit, k4))) return rc;
        for (int i = 0; i < NX; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        if (!all_finite(x, NX)) return -3;
        /* warm start for the next sub-step: the nodes at the end point */
        if ((rc = mct_qs_solve_nodes(x, e, p, n, tol, maxit)) < 0) return rc;
        (void)n0;
    }
    return 0;
}

int mct_qs_outputs(const double *x, double *n, const double *u, const double *e, const double *p,
                   double tol, int maxit, double *y) {
    int it = mct_qs_solve_nodes(x, e, p, n, tol, maxit);
    if (it < 0) return it;
    return mct_quasi_static_outputs(x, n, u, e, p, y) ? -4 : 0;
}

/* ---- quasi-static cable in the ocean environment ----------------------------------------- */
/* Newton on the node balance with the water at the nodes refreshed from their positions at
   every iteration; r_n holds the water frozen (a node's depth moves its water velocity only
   through the profile's gradient, a small change of its drag against the cable's stiffness), so
   the iteration is a chord-like Newton. w holds the hull part on entry; its cable part is
   written. Return codes as mct_qs_solve_nodes. */
static int qs_nodes_w(const double *x, const env_t *E, const double *p, double t, double *n,
                      double *w, double tol, int maxit) {
    double r[NN], r_n[NN * NN], P[3 * NLP];
    int piv[NN];
    for (int it = 0; it <= maxit; ++it) {
        mct_quasi_static_load_points(x, n, p, P);
        fill_cable(E, P, t, w);
        if (maxit == 0) return 0;   /* cable load switched off: the nodes do not matter */
        mct_quasi_static_residual_value_w(x, n, w, p, r);
        if (!all_finite(r, NN)) return -3;
        double rmax = 0.0;
        for (int i = 0; i < NN; ++i) if (fabs(r[i]) > rmax) rmax = fabs(r[i]);
        if (rmax <= tol) return it;
        if (it == maxit) break;
        mct_quasi_static_residual_w(x, n, w, p, r, r_n);
        if (lu_factor(r_n, NN, piv)) return -1;
        lu_solve(r_n, NN, piv, r);
        for (int i = 0; i < NN; ++i) n[i] -= r[i];
    }
    return -2;
}

/* The water vector w at (x, t) with the nodes solved (n: warm start in, solution out). */
static int qs_water(const double *x, double *n, const env_t *E, const double *p, double t,
                    double tol, int maxit, double *w) {
    double P[3 * NLP];
    mct_quasi_static_load_points(x, n, p, P);
    fill_body(E, P, t, w);
    int it = qs_nodes_w(x, E, p, t, n, w, tol, maxit);
    return it < 0 ? it : 0;
}

static int qs_fw(const double *x, double *n, const double *u, const env_t *E, const double *p,
                 double t, double tol, int maxit, double *xdot) {
    double w[NW];
    int rc = qs_water(x, n, E, p, t, tol, maxit, w);
    if (rc) return rc;
    return mct_quasi_static_fw(x, n, u, w, p, xdot) ? -4 : 0;
}

int mct_qs_water(const double *x, double *n, const double *env, const double *p, double t,
                 double tol, int maxit, double *w) {
    env_t E;
    env_unpack(env, &E);
    return qs_water(x, n, &E, p, t, tol, maxit, w);
}

int mct_qs_fw_env(const double *x, double *n, const double *u, const double *env,
                  const double *p, double t, double tol, int maxit, double *xdot) {
    env_t E;
    env_unpack(env, &E);
    return qs_fw(x, n, u, &E, p, t, tol, maxit, xdot);
}

int mct_qs_outputs_env(const double *x, double *n, const double *u, const double *env,
                       const double *p, double t, double tol, int maxit, double *y) {
    env_t E;
    double w[NW];
    env_unpack(env, &E);
    int rc = qs_water(x, n, &E, p, t, tol, maxit, w);
    if (rc) return rc;
    return mct_quasi_static_outputs_w(x, n, u, w, p, y) ? -4 : 0;
}

/* RK4 in the environment: stages at t, t + h/2, t + h/2, t + h. */
int mct_qs_rk4_w(double *x, double *n, const double *u, const double *env, const double *p,
                 double t0, double dt, int nsub, double tol, int maxit) {
    double k1[NX], k2[NX], k3[NX], k4[NX], xt[NX], w[NW];
    double h = dt / nsub;
    env_t E;
    env_unpack(env, &E);
    for (int s = 0; s < nsub; ++s) {
        int rc;
        double t = t0 + s * h;
        if ((rc = qs_fw(x, n, u, &E, p, t, tol, maxit, k1))) return rc;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + 0.5 * h * k1[i];
        if ((rc = qs_fw(xt, n, u, &E, p, t + 0.5 * h, tol, maxit, k2))) return rc;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + 0.5 * h * k2[i];
        if ((rc = qs_fw(xt, n, u, &E, p, t + 0.5 * h, tol, maxit, k3))) return rc;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + h * k3[i];
        if ((rc = qs_fw(xt, n, u, &E, p, t + h, tol, maxit, k4))) return rc;
        for (int i = 0; i < NX; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        if (!all_finite(x, NX)) return -3;
        if ((rc = qs_water(x, n, &E, p, t + h, tol, maxit, w)) < 0) return rc;
    }
    return 0;
}

#else /* MCT_LUMPED */

int mct_lumped_rk4(double *x, const double *u, const double *e, const double *p, double dt,
                   int nsub) {
    double k1[NX], k2[NX], k3[NX], k4[NX], xt[NX];
    double h = dt / nsub;
    for (int s = 0; s < nsub; ++s) {
        if (mct_lumped_f(x, u, e, p, k1)) return -4;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + 0.5 * h * k1[i];
        if (mct_lumped_f(xt, u, e, p, k2)) return -4;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + 0.5 * h * k2[i];
        if (mct_lumped_f(xt, u, e, p, k3)) return -4;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + h * k3[i];
        if (mct_lumped_f(xt, u, e, p, k4)) return -4;
        for (int i = 0; i < NX; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        if (!all_finite(x, NX)) return -3;
    }
    return 0;
}

/* ROS2: W = I - gamma h J; W k1 = f(y); W k2 = f(y + h k1) - 2 k1; y += h (1.5 k1 + 0.5 k2). */
int mct_lumped_ros2(double *x, const double *u, const double *e, const double *p, double dt,
                    int nsub) {
    static const double gamma = 1.0 + 0.70710678118654752440;
    double W[NX * NX], fu[NX * 3], fe[NX * 3], k1[NX], k2[NX], xt[NX];
    int piv[NX];
    double h = dt / nsub;
    if (mct_lumped_jac(x, u, e, p, k1, W, fu, fe)) return -4;
    for (int i = 0; i < NX * NX; ++i) W[i] *= -gamma * h;
    for (int i = 0; i < NX; ++i) W[i * NX + i] += 1.0;
    if (lu_factor(W, NX, piv)) return -1;
    for (int s = 0; s < nsub; ++s) {
        if (s > 0 && mct_lumped_f(x, u, e, p, k1)) return -4;
        lu_solve(W, NX, piv, k1);
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + h * k1[i];
        if (mct_lumped_f(xt, u, e, p, k2)) return -4;
        for (int i = 0; i < NX; ++i) k2[i] -= 2.0 * k1[i];
        lu_solve(W, NX, piv, k2);
        for (int i = 0; i < NX; ++i) x[i] += h * (1.5 * k1[i] + 0.5 * k2[i]);
        if (!all_finite(x, NX)) return -3;
    }
    return 0;
}

/* ---- lumped cable in the ocean environment ----------------------------------------------- */
static void lumped_water(const double *x, const env_t *E, const double *p, double t, double *w) {
    double P[3 * NLP];
    mct_lumped_load_points(x, p, P);
    fill_body(E, P, t, w);
    fill_cable(E, P, t, w);
}

static int lumped_fw(const double *x, const double *u, const env_t *E, const double *p, double t,
                     double *xdot) {
    double w[NW];
    lumped_water(x, E, p, t, w);
    return mct_lumped_fw(x, u, w, p, xdot) ? -4 : 0;
}

int mct_lumped_water(const double *x, const double *env, const double *p, double t, double *w) {
    env_t E;
    env_unpack(env, &E);
    lumped_water(x, &E, p, t, w);
    return 0;
}

int mct_lumped_fw_env(const double *x, const double *u, const double *env, const double *p,
                      double t, double *xdot) {
    env_t E;
    env_unpack(env, &E);
    return lumped_fw(x, u, &E, p, t, xdot);
}

int mct_lumped_outputs_env(const double *x, const double *u, const double *env, const double *p,
                           double t, double *y) {
    env_t E;
    double w[NW];
    env_unpack(env, &E);
    lumped_water(x, &E, p, t, w);
    return mct_lumped_outputs_w(x, u, w, p, y) ? -4 : 0;
}

int mct_lumped_rk4_w(double *x, const double *u, const double *env, const double *p, double t0,
                     double dt, int nsub) {
    double k1[NX], k2[NX], k3[NX], k4[NX], xt[NX];
    double h = dt / nsub;
    env_t E;
    env_unpack(env, &E);
    for (int s = 0; s < nsub; ++s) {
        double t = t0 + s * h;
        if (lumped_fw(x, u, &E, p, t, k1)) return -4;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + 0.5 * h * k1[i];
        if (lumped_fw(xt, u, &E, p, t + 0.5 * h, k2)) return -4;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + 0.5 * h * k2[i];
        if (lumped_fw(xt, u, &E, p, t + 0.5 * h, k3)) return -4;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + h * k3[i];
        if (lumped_fw(xt, u, &E, p, t + h, k4)) return -4;
        for (int i = 0; i < NX; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        if (!all_finite(x, NX)) return -3;
    }
    return 0;
}

/* ROS2 in the environment. A W-method keeps its order for any W, so W is built from the
   Jacobian of the linear-profile model at e_jac (the profile's speed, gradient and direction at
   the turbine, water velocity frozen: no wave terms); the stages see the full environment at
   their times (t and t + h: the non-autonomous form with t as a state whose W row is 1). */
int mct_lumped_ros2_w(double *x, const double *u, const double *env, const double *e_jac,
                      const double *p, double t0, double dt, int nsub) {
    static const double gamma = 1.0 + 0.70710678118654752440;
    double W[NX * NX], fu[NX * 3], fe[NX * 3], k1[NX], k2[NX], xt[NX];
    int piv[NX];
    double h = dt / nsub;
    env_t E;
    env_unpack(env, &E);
    if (mct_lumped_jac(x, u, e_jac, p, k1, W, fu, fe)) return -4;
    for (int i = 0; i < NX * NX; ++i) W[i] *= -gamma * h;
    for (int i = 0; i < NX; ++i) W[i * NX + i] += 1.0;
    if (lu_factor(W, NX, piv)) return -1;
    for (int s = 0; s < nsub; ++s) {
        double t = t0 + s * h;
        if (lumped_fw(x, u, &E, p, t, k1)) return -4;
        lu_solve(W, NX, piv, k1);
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + h * k1[i];
        if (lumped_fw(xt, u, &E, p, t + h, k2)) return -4;
        for (int i = 0; i < NX; ++i) k2[i] -= 2.0 * k1[i];
        lu_solve(W, NX, piv, k2);
        for (int i = 0; i < NX; ++i) x[i] += h * (1.5 * k1[i] + 0.5 * k2[i]);
        if (!all_finite(x, NX)) return -3;
    }
    return 0;
}

#endif
