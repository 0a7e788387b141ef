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
 */
#include <math.h>
#include <string.h>

#if defined(MCT_LUMPED)
#include "mct_lumped.h"
#define NX MCT_LUMPED_NX
#define NP MCT_LUMPED_NP
#define NY MCT_LUMPED_NY
#elif defined(MCT_QS)
#include "mct_quasi_static.h"
#define NX MCT_QUASI_STATIC_NX
#define NN MCT_QUASI_STATIC_NN
#define NP MCT_QUASI_STATIC_NP
#define NY MCT_QUASI_STATIC_NY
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

#endif
