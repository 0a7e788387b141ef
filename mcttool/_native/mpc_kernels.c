/* Per-sample kernels of the tracking MPC (mcttool.control.kernels loads them through ctypes).
 *
 * They do, on preallocated buffers, the scalar work of TrackingMPC.make_step that costs more
 * in Python than in arithmetic: the rate-limited reference and the scaled parameter vector
 * (mpc_prepare), the QP's linear term and bounds from it (mpc_qp_data), the optimality
 * certificate of a QP solution (mpc_certify), the polish of a solution on its active set
 * (mpc_polish) and the new input with its clip to the level bounds (mpc_finish). Each has a
 * numpy twin in kernels.py or qp_solvers.py (tests/control/test_mpc_kernels.py); the operations
 * and their order follow the Python code, so both give the same doubles -- except the polish,
 * whose twin solves the Schur system by LU instead of Cholesky (agreement to round-off).
 */
#include <math.h>

/* Shape the reference and pack p = [(x - x_eq)/sx, (u - u_eq)/su, w/sx, (r - z_eq)/sz,
 * y_off/sz, 1]. r_i moves from *r_now toward target_i by at most step per sample (step < 0:
 * no shaping); *r_now becomes r_0 and ref_out holds r. Returns 0, or -1 if an input is not
 * finite (nothing is written then). */
int mpc_prepare(int nx, int nu, int N, const double *x, const double *x_eq, const double *sx,
                const double *u, const double *u_eq, const double *su, const double *w,
                const double *target, double *r_now, double step, double z_eq, double sz,
                double y_off, double *ref_out, double *p)
{
    int i;
    for (i = 0; i < nx; i++)
        if (!isfinite(x[i]) || !isfinite(w[i])) return -1;
    for (i = 0; i < nu; i++)
        if (!isfinite(u[i])) return -1;
    for (i = 0; i < N; i++)
        if (!isfinite(target[i])) return -1;
    if (!isfinite(y_off)) return -1;
    if (step >= 0.0) {
        double r = *r_now;
        for (i = 0; i < N; i++) {
            double d = target[i] - r;
            /* min(max(d, -step), step), as in TrackingMPC.shape_reference */
            if (d < -step) d = -step;
            if (d > step) d = step;
            r += d;
            ref_out[i] = r;
        }
    } else {
        for (i = 0; i < N; i++) ref_out[i] = target[i];
    }
    *r_now = ref_out[0];
    for (i = 0; i < nx; i++) p[i] = (x[i] - x_eq[i]) / sx[i];
    for (i = 0; i < nu; i++) p[nx + i] = (u[i] - u_eq[i]) / su[i];
    for (i = 0; i < nx; i++) p[nx + nu + i] = w[i] / sx[i];
    for (i = 0; i < N; i++) p[2 * nx + nu + i] = (ref_out[i] - z_eq) / sz;
    p[2 * nx + nu + N] = y_off / sz;
    p[2 * nx + nu + N + 1] = 1.0;
    return 0;
}

/* The QP data of one sample from p (mcttool.control.condensed): g = Gc [p; 1] (Gc = [G, g0],
 * n x (n_p + 1)); the input-level rows j < n_du, l_j = lev_lo_j - p_u[j mod nu] and
 * u_j = lev_hi_j - p_u[j mod nu] (p_u = p[iu..iu+nu-1]); the depth rows, upper
 * z - eps <= z_hi - Fz p and lower z + eps >= z_lo - Fz p (Fz: N x n_p), the other sides absent
 * (+-inf_bound). */
void mpc_qp_data(int n, int n_p, int n_du, int nu, int N, int iu, const double *Gc,
                 const double *Fz, const double *p, const double *lev_lo, const double *lev_hi,
                 double z_lo, double z_hi, double inf_bound, double *g, double *l, double *u)
{
    int i, j;
    for (i = 0; i < n; i++) {
        const double *Gi = Gc + (long)i * (n_p + 1);
        double s = 0.0;
        for (j = 0; j < n_p; j++) s += Gi[j] * p[j];
        g[i] = Gi[n_p] + s;
    }
    for (j = 0; j < n_du; j++) {
        l[j] = lev_lo[j] + -p[iu + j % nu];
        u[j] = lev_hi[j] + -p[iu + j % nu];
    }
    for (i = 0; i < N; i++) {
        const double *Fi = Fz + (long)i * n_p;
        double s = 0.0;
        for (j = 0; j < n_p; j++) s += Fi[j] * p[j];
        l[n_du + i] = -inf_bound;
        u[n_du + i] = z_hi + -s;
        l[n_du + N + i] = z_lo + -s;
        u[n_du + N + i] = inf_bound;
    }
}

/* Certificate of a primal-dual pair of  min 1/2 v'Hv + g'v  s.t.  lo <= [I; C] v <= hi
 * (rows: the n variable boxes, then the m rows of C; z = [z_box; z_in] with proxsuite's signs:
 * z > 0 on an active upper side, z < 0 on a lower one). Accepted (returns 1) if
 *   the primal violation <= tol, |Hv + g + z_box + C'z_in|_inf <= tol,
 *   every multiplier on a side that is absent (|bound| >= 1e18) or inactive by more than 1e-6
 *   is <= tol, and the sum over present sides of |multiplier x gap| <= gap_tol max(1, |J|),
 *   J = 1/2 v'Hv + g'v (with stationarity, that sum bounds the objective error).
 * res = [primal, stationarity, sign, gap sum, J]; work holds n doubles. H (n x n, symmetric)
 * and C (m x n) are row-major. */
int mpc_certify(int n, int m, const double *H, const double *C, const double *g,
                const double *lo, const double *hi, const double *v, const double *z,
                double tol, double gap_tol, double *work, double *res)
{
    double primal = 0.0, dual = 0.0, sign = 0.0, gap = 0.0, vHv = 0.0, gv = 0.0, J;
    int i, j;
    for (i = 0; i < n + m; i++) {       /* a NaN would pass every comparison below */
        if (!isfinite(z[i]) || (i < n && !isfinite(v[i]))) {
            for (j = 0; j < 5; j++) res[j] = NAN;
            return 0;
        }
    }
    for (i = 0; i < n; i++) {           /* work = Hv + g + z_box */
        const double *Hi = H + (long)i * n;
        double s = 0.0;
        for (j = 0; j < n; j++) s += Hi[j] * v[j];
        vHv += v[i] * s;
        gv += g[i] * v[i];
        work[i] = s + g[i] + z[i];
    }
    for (i = 0; i < n + m; i++) {
        double val, zp, zm, ghi, glo;
        if (i < n) {
            val = v[i];
        } else {                        /* row k of C: its value and its share of C'z_in */
            const double *Ck = C + (long)(i - n) * n;
            const double zi = z[i];
            val = 0.0;
            for (j = 0; j < n; j++) val += Ck[j] * v[j];
            if (zi != 0.0)              /* inactive rows (most) carry an exact 0 */
                for (j = 0; j < n; j++) work[j] += Ck[j] * zi;
        }
        ghi = hi[i] - val;
        glo = val - lo[i];
        if (-ghi > primal) primal = -ghi;
        if (-glo > primal) primal = -glo;
        zp = z[i] > 0.0 ? z[i] : 0.0;
        zm = z[i] < 0.0 ? -z[i] : 0.0;
        if (hi[i] < 1e18) {
            if (ghi > 1e-6 && zp > sign) sign = zp;
            gap += fabs(zp * ghi);
        } else if (zp > sign) {
            sign = zp;
        }
        if (lo[i] > -1e18) {
            if (glo > 1e-6 && zm > sign) sign = zm;
            gap += fabs(zm * glo);
        } else if (zm > sign) {
            sign = zm;
        }
    }
    for (j = 0; j < n; j++)
        if (fabs(work[j]) > dual) dual = fabs(work[j]);
    J = 0.5 * vHv + gv;
    res[0] = primal;
    res[1] = dual;
    res[2] = sign;
    res[3] = gap;
    res[4] = J;
    J = fabs(J);
    return primal <= tol && dual <= tol && sign <= tol && gap <= gap_tol * (J > 1.0 ? J : 1.0);
}

/* New input u_out = clip(u_prev + (move * move_to_input) * su, u_min, u_max); returns 1 if the
 * largest excess clipped exceeds clip_tol of the input's range. */
int mpc_finish(int nu, const double *u_prev, const double *move, const double *move_to_input,
               const double *su, const double *u_min, const double *u_max, double clip_tol,
               double *u_out)
{
    int i, clipped = 0;
    for (i = 0; i < nu; i++) {
        double un = u_prev[i] + (move[i] * move_to_input[i]) * su[i];
        double c = un < u_min[i] ? u_min[i] : (un > u_max[i] ? u_max[i] : un);
        if (fabs(c - un) / (u_max[i] - u_min[i]) > clip_tol) clipped = 1;
        u_out[i] = c;
    }
    return clipped;
}

/* Polish of a QP solution on its active set (ProxsuiteSolver._polish): the rows i of
 * A = [I; C] ((n + m) x n, row-major) with |z_i| > threshold max(1, max|z|) are taken as
 * equalities at the bound of z_i's sign (hi if z_i > 0, else lo) and
 *   min 1/2 v'Hv + g'v  s.t.  A_a v = b_a
 * is solved through the Schur complement S = A_a H^-1 A_a' (symmetric positive definite for
 * independent rows; Cholesky): S lam = -(b_a + A_a H^-1 g), v = -H^-1 g - (A_a H^-1)' lam,
 * z_out = lam on the active rows, 0 elsewhere. Hinv (n x n) and AHinv = A H^-1 ((n + m) x n)
 * are precomputed. Work: idx (n + m ints), S ((n + m)^2 doubles at most k^2 used), rhs (n + m).
 * Returns the number of active rows, or -1 if S is not positive definite (dependent rows;
 * nothing usable is written then). */
int mpc_polish(int n, int m, const double *Hinv, const double *A, const double *AHinv,
               const double *g, const double *lo, const double *hi, const double *z,
               double threshold, int *idx, double *S, double *rhs, double *v_out,
               double *z_out)
{
    int i, j, r, k = 0;
    const int nr = n + m;
    double zmax = 1.0, cut;
    for (i = 0; i < nr; i++)
        if (fabs(z[i]) > zmax) zmax = fabs(z[i]);
    cut = threshold * zmax;
    for (i = 0; i < nr; i++) {
        z_out[i] = 0.0;
        if (fabs(z[i]) > cut) idx[k++] = i;
    }
    for (i = 0; i < n; i++) {           /* v = -H^-1 g */
        const double *Hi = Hinv + (long)i * n;
        double s = 0.0;
        for (j = 0; j < n; j++) s += Hi[j] * g[j];
        v_out[i] = -s;
    }
    if (k == 0) return 0;
    for (r = 0; r < k; r++) {           /* S (lower triangle) and the right-hand side */
        const double *Mr = AHinv + (long)idx[r] * n;
        double s = 0.0;
        for (j = 0; j < n; j++) s += Mr[j] * g[j];
        rhs[r] = -((z[idx[r]] > 0.0 ? hi[idx[r]] : lo[idx[r]]) + s);
        for (i = 0; i <= r; i++) {
            const double *Ai = A + (long)idx[i] * n;
            double t = 0.0;
            for (j = 0; j < n; j++) t += Mr[j] * Ai[j];
            S[(long)r * k + i] = t;
        }
    }
    for (j = 0; j < k; j++) {           /* Cholesky S = L L' in place (lower triangle) */
        double d = S[(long)j * k + j];
        for (r = 0; r < j; r++) d -= S[(long)j * k + r] * S[(long)j * k + r];
        if (!(d > 0.0)) return -1;
        d = sqrt(d);
        S[(long)j * k + j] = d;
        for (i = j + 1; i < k; i++) {
            double t = S[(long)i * k + j];
            for (r = 0; r < j; r++) t -= S[(long)i * k + r] * S[(long)j * k + r];
            S[(long)i * k + j] = t / d;
        }
    }
    for (i = 0; i < k; i++) {           /* L y = rhs, then L' lam = y (lam in rhs) */
        double t = rhs[i];
        for (r = 0; r < i; r++) t -= S[(long)i * k + r] * rhs[r];
        rhs[i] = t / S[(long)i * k + i];
    }
    for (i = k - 1; i >= 0; i--) {
        double t = rhs[i];
        for (r = i + 1; r < k; r++) t -= S[(long)r * k + i] * rhs[r];
        rhs[i] = t / S[(long)i * k + i];
    }
    for (r = 0; r < k; r++) {           /* v -= (A_a H^-1)' lam */
        const double *Mr = AHinv + (long)idx[r] * n;
        const double lam = rhs[r];
        z_out[idx[r]] = lam;
        for (j = 0; j < n; j++) v_out[j] -= Mr[j] * lam;
    }
    for (j = 0; j < n; j++)
        if (!isfinite(v_out[j])) return -1;
    return k;
}
