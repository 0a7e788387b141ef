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
 *   [6] turbulence at the hull's load points (0/1)
 *   [ENV_HDR ..]  depth[nz] vN[nz] vE[nz] vD[nz]      profile table, depth increasing (m, m/s)
 *   then per frequency i: k, omega, q = exp(-2 k h), sum_j a_ij       (1/m, rad/s, 1, m/s)
 *   then per component (i, j), frequency-major: a, cos(theta), sin(theta), phase
 *   then, if [6], the turbulence (NED, m/s) added at the rotor, at the main body's stations and
 *   at the chamber's stations: 3 x 3 values (fact sheet §9.2: the rotor sees its disc, the body
 *   the rotor-centre point, the chamber its own point; the cable nodes see the current only)
 * a = A g k / (omega (1 + q)), so that with E = exp(-k Z) (Z the depth, clamped to [0, h])
 *   cosh k(h-Z) / cosh kh * A g k / omega = a (E + q / E),   sinh k(h-Z) / cosh kh * ... = a (E - q / E);
 * with psi = k (X cos theta + Y sin theta) - omega t + phase (surface elevation A sin psi):
 *   V_N, V_E = a (E + q/E) sin psi (cos theta, sin theta),  V_D = a (E - q/E) cos psi,
 *   dV/dt = -omega a (E + q/E) cos psi (cos, sin), +omega a (E - q/E) sin psi;
 *   dV/dZ = -k a (E - q/E) sin psi (cos, sin), -k a (E + q/E) cos psi.
 * The profile is interpolated linearly in depth per NED component and held constant outside
 * the table. A component whose largest velocity amplitude a max(E + q/E) over the points of a
 * line is below WAVE_TOL is left out there (it is deep enough to change no velocity by more).
 *
 * In the integrators the wave part is evaluated once per sub-step, at its mid-time t + h/2 and
 * the load points at its start, and held over its stages (the midpoint rule keeps the forcing
 * second order in time: relative error ~ (omega h)^2 / 24, 4e-4 at 2 rad/s and h = 0.05 s); the
 * profile is evaluated at every stage's positions. The other entry points are exact at t. */
#define ENV_HDR 8
#define WAVE_TOL 1e-7

/* The wave sums run over contiguous arrays of components in GCC/Clang vector types of VW
   doubles: one register, SSE2 at the x86-64 baseline (VW 2), AVX2 when the library is built
   for it (VW 4, mcttool.plant.backends.cflags). The operations are the scalar ones lane by
   lane, so a component's terms round as in scalar code; only the order of the sums over
   components depends on VW. */
#ifdef __AVX2__
#define VW 4
#else
#define VW 2
#endif
typedef double vd __attribute__((vector_size(8 * VW)));
typedef unsigned long long vu __attribute__((vector_size(8 * VW)));
#define VLOAD(p) (*(const vd *)(p))

static inline double vsum(const vd *v) {
    double s = (*v)[0];
    for (int l = 1; l < VW; ++l) s += (*v)[l];
    return s;
}

/* x^n for n >= 0 by repeated squaring */
static inline double powi(double x, int n) {
    double r = 1.0;
    for (; n; n >>= 1, x *= x) if (n & 1) r *= x;
    return r;
}

/* the fdlibm kernel polynomials: sin r and cos r for |r| <= pi/4 (error below 1 ulp) */
static inline void sincos_kernel(vd r, vd *sr, vd *cr) {
    static const double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
        S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
        S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
    static const double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
        C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
        C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
    vd z = r * r;
    *sr = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    *cr = 1.0 - 0.5 * z + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
}

/* sin and cos of the VW arguments at px: Cody-Waite reduction by pi/2 (two-part constant,
   exact for |x| < 1e9) and the fdlibm kernel polynomials on [-pi/4, pi/4] (error below 2 ulp);
   the wave sums need ~1000 per sub-step. The multiple n of pi/2 is x 2/pi rounded to nearest
   by adding and subtracting 1.5 2^52 (the sum's low mantissa bits are n in two's complement,
   so its two lowest bits are the quadrant n mod 4), and the quadrant picks and negates the
   kernels by bit masks, without branches: (s, c) = (sr, cr), (cr, -sr), (-sr, -cr), (-cr, sr)
   in quadrants 0..3. */
static inline void sincos_vec(const double *px, vd *s, vd *c) {
    static const double pio2_1 = 1.57079632673412561417e+00, pio2_1t = 6.07710050650619224932e-11;
    const double shift = 6755399441055744.0;                 /* 1.5 2^52 */
    vd x = VLOAD(px), sr, cr;
    vd big = x * 0.63661977236758134308 + shift;
    vd n = big - shift;
    sincos_kernel((x - n * pio2_1) - n * pio2_1t, &sr, &cr);
    vu q = (vu)big, bs = (vu)sr, bc = (vu)cr;
    vu swap = -(q & 1);                                      /* all ones in quadrants 1, 3 */
    vu ns = (q & 2) << 62, nc = ((q + 1) & 2) << 62;   /* sign bits: s in 2, 3; c in 1, 2 */
    *s = (vd)(((bs & ~swap) | (bc & swap)) ^ ns);
    *c = (vd)(((bc & ~swap) | (bs & swap)) ^ nc);
}

/* the same for arguments |x| <= pi/4, where the reduction is the identity (n = 0) */
static inline void sincos_small_vec(const double *px, vd *s, vd *c) {
    sincos_kernel(VLOAD(px), s, c);
}

typedef struct {
    int nz, nf, nd, on_cable, accel;
    double h;
    const double *z, *vn, *ve, *vd, *fr, *cp;
    const double *tp;           /* turbulence at the rotor, main body, chamber (or NULL) */
} env_t;

static void env_unpack(const double *env, env_t *E) {
    E->nz = (int)env[0]; E->nf = (int)env[1]; E->nd = (int)env[2];
    E->h = env[3]; E->on_cable = env[4] != 0.0; E->accel = env[5] != 0.0;
    E->z = env + ENV_HDR; E->vn = E->z + E->nz; E->ve = E->vn + E->nz; E->vd = E->ve + E->nz;
    E->fr = E->vd + E->nz; E->cp = E->fr + 4 * E->nf;
    E->tp = env[6] != 0.0 ? E->cp + 4 * E->nf * E->nd : NULL;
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
   points P0 + m dP, m = 0..npts-1 (a straight, equally spaced line, npts <= NLP). The phase of
   point m is point 0's plus m times the step's, so one sin/cos pair of each gives all points by
   rotation, z_{m+1} = z_m (cos + i sin)(step); the depth factors likewise, E_{m+1} = E_m dE and
   (q/E)_{m+1} = (q/E)_m / dE. The kept components of all frequencies are gathered into
   contiguous arrays of up to WAVE_CHUNK (their phases, amplitudes and depth factors at point
   0); then, VW components at a time, their sin/cos pairs are computed and the components
   followed along the line in registers, adding into one VW-lane sum per point and quantity.
   vel/acc: 3 per point. */
#define WAVE_CHUNK 256
typedef struct {
    double psi[WAVE_CHUNK], dpsi[WAVE_CHUNK];     /* phase at point 0, its step along the line */
    double a[WAVE_CHUNK], ac[WAVE_CHUNK], as[WAVE_CHUNK];   /* a, a cos theta, a sin theta */
    double e[WAVE_CHUNK], de[WAVE_CHUNK];         /* E at point 0, its factor per step */
    double w[WAVE_CHUNK], dw[WAVE_CHUNK];         /* q / E at point 0, 1 / dE */
    double om[WAVE_CHUNK], k[WAVE_CHUNK];
    double dpsi_max;                              /* the largest |dpsi| */
} __attribute__((aligned(8 * VW))) wave_chunk;

/* The sums of a chunk's n components at the npts points, added to vel (acc, grad if given):
   with_acc, with_grad are constants at each call, so each case compiles to its own loop. */
static inline __attribute__((always_inline)) void
chunk_sums(wave_chunk *B, int n, int npts, double *vel, double *acc, double *grad,
           const int with_acc, const int with_grad) {
    enum { NS = 9 };
    vd S[NS * NLP];         /* per point: V_N V_E V_D, the three of dV/dt, the three of dV/dZ */
    for (; n % VW; ++n) {   /* pad with components of zero amplitude */
        B->psi[n] = B->dpsi[n] = B->a[n] = B->ac[n] = B->as[n] = B->w[n] = 0.0;
        B->om[n] = B->k[n] = 0.0;
        B->e[n] = B->de[n] = B->dw[n] = 1.0;
    }
    for (int i = 0; i < NS * npts; ++i) S[i] = (vd){0.0};
    for (int j = 0; j < n; j += VW) {
        vd sn, cs, rs, rc;
        sincos_vec(B->psi + j, &sn, &cs);
        if (npts > 1 && B->dpsi_max <= 0.785) sincos_small_vec(B->dpsi + j, &rs, &rc);
        else if (npts > 1) sincos_vec(B->dpsi + j, &rs, &rc);
        else { rs = (vd){0.0}; rc = rs + 1.0; }
        vd a = VLOAD(B->a + j), ac = VLOAD(B->ac + j), as = VLOAD(B->as + j);
        vd e = VLOAD(B->e + j), de = VLOAD(B->de + j), w = VLOAD(B->w + j), dw = VLOAD(B->dw + j);
        for (int m = 0; m < npts; ++m) {
            vd *s = S + NS * m;
            vd Ch = e + w, Sh = e - w, Cs = Ch * sn, Sc = Sh * cs;
            s[0] += ac * Cs; s[1] += as * Cs; s[2] += a * Sc;
            if (with_acc) {
                vd om = VLOAD(B->om + j), Cc = om * (Ch * cs), Ss = om * (Sh * sn);
                s[3] += ac * Cc; s[4] += as * Cc; s[5] += a * Ss;
            }
            if (with_grad) {
                vd k = VLOAD(B->k + j), Ss = k * (Sh * sn), Cc = k * (Ch * cs);
                s[6] += ac * Ss; s[7] += as * Ss; s[8] += a * Cc;
            }
            vd t = sn * rc + cs * rs;
            cs = cs * rc - sn * rs; sn = t;
            e *= de; w *= dw;
        }
    }
    for (int m = 0; m < npts; ++m) {
        const vd *s = S + NS * m;
        for (int c = 0; c < 3; ++c) vel[3 * m + c] += vsum(s + c);
        if (with_acc) {
            acc[3 * m] -= vsum(s + 3); acc[3 * m + 1] -= vsum(s + 4); acc[3 * m + 2] += vsum(s + 5);
        }
        if (with_grad) for (int c = 0; c < 3; ++c) grad[c] -= vsum(s + 6 + c);
    }
}

static void wave_chunk_sums(wave_chunk *B, int n, int npts, double *vel, double *acc,
                            double *grad) {
    if (grad && acc) chunk_sums(B, n, npts, vel, acc, grad, 1, 1);
    else if (grad) chunk_sums(B, n, npts, vel, acc, grad, 0, 1);
    else if (acc) chunk_sums(B, n, npts, vel, acc, grad, 1, 0);
    else chunk_sums(B, n, npts, vel, acc, grad, 0, 0);
}

static void waves_line(const env_t *E, double t, const double *P0, const double *dP, int npts,
                       double *vel, double *acc, double *grad) {
    wave_chunk B;
    double Zl = P0[2] + (npts - 1) * dP[2];
    if (npts > 1 && (P0[2] < 0.0 || P0[2] > E->h || Zl < 0.0 || Zl > E->h)) {
        for (int m = 0; m < npts; ++m) {        /* clamping breaks the line: point by point */
            double Pm[3] = {P0[0] + m * dP[0], P0[1] + m * dP[1], P0[2] + m * dP[2]};
            waves_line(E, t, Pm, dP, 1, vel + 3 * m, acc ? acc + 3 * m : NULL, NULL);
        }
        return;
    }
    double Z0 = fmin(fmax(P0[2], 0.0), E->h);
    int n = 0, nd = E->nd;
    B.dpsi_max = 0.0;
    for (int i = 0; i < E->nf; ++i) {
        const double *f = E->fr + 4 * i;
        double k = f[0], om = f[1], q = f[2];
        /* E <= 1 and q/E = exp(-k (2h - Z)) <= 1 on [0, h], so E + q/E <= 2: a frequency
           whose amplitudes sum below WAVE_TOL / 4 fails the test below at every depth */
        if (4.0 * f[3] < WAVE_TOL) continue;
        double E0 = exp(-k * Z0), dE = (npts > 1) ? exp(-k * dP[2]) : 1.0;
        double w0 = q / E0, dw = (npts > 1) ? 1.0 / dE : 1.0;
        double El = E0 * powi(dE, npts - 1), wl = w0 * powi(dw, npts - 1);    /* E, q/E at the end */
        double Emax = E0 > El ? E0 + wl : El + w0;
        if (f[3] * Emax < WAVE_TOL) continue;
        double omt = om * t;
        const double *c = E->cp + 4 * i * nd;
        for (int j = 0; j < nd; ++j, c += 4) {    /* the components kept on this line */
            if (c[0] * Emax < WAVE_TOL) continue;
            B.psi[n] = k * (P0[0] * c[1] + P0[1] * c[2]) - omt + c[3];
            B.dpsi[n] = k * (dP[0] * c[1] + dP[1] * c[2]);
            if (fabs(B.dpsi[n]) > B.dpsi_max) B.dpsi_max = fabs(B.dpsi[n]);
            B.a[n] = c[0]; B.ac[n] = c[0] * c[1]; B.as[n] = c[0] * c[2];
            B.e[n] = E0; B.de[n] = dE; B.w[n] = w0; B.dw[n] = dw;
            B.om[n] = om; B.k[n] = k;
            if (++n == WAVE_CHUNK) {
                wave_chunk_sums(&B, n, npts, vel, acc, grad);
                n = 0; B.dpsi_max = 0.0;
            }
        }
    }
    if (n) wave_chunk_sums(&B, n, npts, vel, acc, grad);
}

/* The cable nodes' share of wave_part: their wave velocities, if the environment puts waves on
   the cable (added to wv). */
static void wave_part_cable(const env_t *E, const double *P, double t, double *wv) {
    double zero[3] = {0.0, 0.0, 0.0};
    if (E->on_cable)
        for (int k = LP_CABLE; k < NLP; ++k) waves_line(E, t, P + 3 * k, zero, 1, wv + 3 * k, NULL, NULL);
}

/* The wave part of w at time t and load points P: velocities at the rotor and the stations
   (and the cable nodes if the environment says so), dV/dZ at the rotor, station accelerations. */
static void wave_part(const env_t *E, const double *P, double t, double *wv) {
    double zero[3] = {0.0, 0.0, 0.0};
    for (int k = 0; k < NW; ++k) wv[k] = 0.0;
    if (E->nf == 0) return;
    waves_line(E, t, P, zero, 1, wv, NULL, wv + W_GRAD);
    for (int b = 0; b < 2; ++b) {
        int first = b ? LP_VBC : LP_MAIN;
        const double *P0 = P + 3 * first;
        double dP[3] = {P0[3] - P0[0], P0[4] - P0[1], P0[5] - P0[2]};
        waves_line(E, t, P0, dP, NSTRIP, wv + 3 * first,
                   E->accel ? wv + W_ACC + 3 * NSTRIP * b : NULL, NULL);
    }
    wave_part_cable(E, P, t, wv);
}

/* w = the profile at the load points' depths (all points, or the cable nodes only) plus the
   wave part wv (NULL: calm). */
static void profile_part(const env_t *E, const double *P, const double *wv, double *w,
                         int cable_only) {
    int k0 = cable_only ? LP_CABLE : 0;
    for (int k = k0; k < NLP; ++k) profile_at(E, P[3 * k + 2], w + 3 * k, k == 0 ? w + W_GRAD : NULL);
    if (!cable_only) for (int k = W_ACC; k < NW; ++k) w[k] = 0.0;
    if (!cable_only && E->tp)
        for (int k = 0; k < LP_CABLE; ++k) {
            const double *tb = E->tp + 3 * (k < LP_MAIN ? 0 : k < LP_VBC ? 1 : 2);
            for (int c = 0; c < 3; ++c) w[3 * k + c] += tb[c];
        }
    if (!wv) return;
    for (int k = 3 * k0; k < 3 * NLP; ++k) w[k] += wv[k];
    if (!cable_only) for (int k = W_GRAD; k < NW; ++k) w[k] += wv[k];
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
   written (profile at the current nodes plus the wave part wv). Codes as mct_qs_solve_nodes. */
static int qs_nodes_w(const double *x, const env_t *E, const double *p, const double *wv,
                      double *n, double *w, double tol, int maxit) {
    double r[NN], r_n[NN * NN], P[3 * NLP];
    int piv[NN];
    for (int it = 0; it <= maxit; ++it) {
        mct_quasi_static_load_points(x, n, p, P);
        profile_part(E, P, wv, w, 1);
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

/* The water vector w at x with the wave part wv (NULL: evaluated exactly at t), nodes solved
   (n: warm start in, solution out). */
static int qs_water(const double *x, double *n, const env_t *E, const double *p, double t,
                    const double *wv, double tol, int maxit, double *w) {
    double P[3 * NLP], own[NW];
    mct_quasi_static_load_points(x, n, p, P);
    if (!wv) { wave_part(E, P, t, own); wv = own; }
    profile_part(E, P, wv, w, 0);
    int it = qs_nodes_w(x, E, p, wv, n, w, tol, maxit);
    return it < 0 ? it : 0;
}

static int qs_fw(const double *x, double *n, const double *u, const env_t *E, const double *p,
                 double t, const double *wv, double tol, int maxit, double *xdot) {
    double w[NW];
    int rc = qs_water(x, n, E, p, t, wv, tol, maxit, w);
    if (rc) return rc;
    return mct_quasi_static_fw(x, n, u, w, p, xdot) ? -4 : 0;
}

int mct_qs_water(const double *x, double *n, const double *env, const double *p, double t,
                 double tol, int maxit, double *w) {
    env_t E;
    env_unpack(env, &E);
    return qs_water(x, n, &E, p, t, NULL, tol, maxit, w);
}

int mct_qs_fw_env(const double *x, double *n, const double *u, const double *env,
                  const double *p, double t, double tol, int maxit, double *xdot) {
    env_t E;
    env_unpack(env, &E);
    return qs_fw(x, n, u, &E, p, t, NULL, tol, maxit, xdot);
}

int mct_qs_outputs_env(const double *x, double *n, const double *u, const double *env,
                       const double *p, double t, double tol, int maxit, double *y) {
    env_t E;
    double w[NW];
    env_unpack(env, &E);
    int rc = qs_water(x, n, &E, p, t, NULL, tol, maxit, w);
    if (rc) return rc;
    return mct_quasi_static_outputs_w(x, n, u, w, p, y) ? -4 : 0;
}

/* RK4 in the environment: the profile at every stage, the waves once per sub-step (above). */
int mct_qs_rk4_w(double *x, double *n, const double *u, const double *env, const double *p,
                 double t0, double dt, int nsub, double tol, int maxit) {
    double k1[NX], k2[NX], k3[NX], k4[NX], xt[NX], w[NW], wv[NW], P[3 * NLP];
    double h = dt / nsub;
    env_t E;
    env_unpack(env, &E);
    for (int s = 0; s < nsub; ++s) {
        int rc;
        double t = t0 + s * h;
        mct_quasi_static_load_points(x, n, p, P);
        wave_part(&E, P, t + 0.5 * h, wv);
        if ((rc = qs_fw(x, n, u, &E, p, t, wv, tol, maxit, k1))) return rc;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + 0.5 * h * k1[i];
        if ((rc = qs_fw(xt, n, u, &E, p, t + 0.5 * h, wv, tol, maxit, k2))) return rc;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + 0.5 * h * k2[i];
        if ((rc = qs_fw(xt, n, u, &E, p, t + 0.5 * h, wv, tol, maxit, k3))) return rc;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + h * k3[i];
        if ((rc = qs_fw(xt, n, u, &E, p, t + h, wv, tol, maxit, k4))) return rc;
        for (int i = 0; i < NX; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        if (!all_finite(x, NX)) return -3;
        if ((rc = qs_water(x, n, &E, p, t + h, wv, tol, maxit, w)) < 0) return rc;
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
/* w at x: the profile at the load points plus the wave part wv (NULL: evaluated exactly at t). */
static void lumped_water(const double *x, const env_t *E, const double *p, double t,
                         const double *wv, double *w) {
    double P[3 * NLP], own[NW];
    mct_lumped_load_points(x, p, P);
    if (!wv) { wave_part(E, P, t, own); wv = own; }
    profile_part(E, P, wv, w, 0);
}

static int lumped_fw(const double *x, const double *u, const env_t *E, const double *p, double t,
                     const double *wv, double *xdot) {
    double w[NW];
    lumped_water(x, E, p, t, wv, w);
    return mct_lumped_fw(x, u, w, p, xdot) ? -4 : 0;
}

/* the wave part of a sub-step: at its mid-time, at the load points of its start */
static void lumped_substep_waves(const double *x, const env_t *E, const double *p, double t_mid,
                                 double *wv) {
    double P[3 * NLP];
    mct_lumped_load_points(x, p, P);
    wave_part(E, P, t_mid, wv);
}

int mct_lumped_water(const double *x, const double *env, const double *p, double t, double *w) {
    env_t E;
    env_unpack(env, &E);
    lumped_water(x, &E, p, t, NULL, w);
    return 0;
}

int mct_lumped_fw_env(const double *x, const double *u, const double *env, const double *p,
                      double t, double *xdot) {
    env_t E;
    env_unpack(env, &E);
    return lumped_fw(x, u, &E, p, t, NULL, xdot);
}

int mct_lumped_outputs_env(const double *x, const double *u, const double *env, const double *p,
                           double t, double *y) {
    env_t E;
    double w[NW];
    env_unpack(env, &E);
    lumped_water(x, &E, p, t, NULL, w);
    return mct_lumped_outputs_w(x, u, w, p, y) ? -4 : 0;
}

/* The outputs in the water of mct_lumped_outputs_env with the hull's load points (rotor and
   stations) at rest and the cable's as there: exact for the cable's outputs (the tension at the
   attachment point and its components, the top element's force, see no water but the cable's),
   not for the rotor's. The loop records the tension every sample; this leaves out the wave sums
   over the hull, most of an outputs_env call. */
int mct_lumped_cable_outputs_env(const double *x, const double *u, const double *env,
                                 const double *p, double t, double *y) {
    env_t E;
    double P[3 * NLP], wv[NW], w[NW];
    env_unpack(env, &E);
    mct_lumped_load_points(x, p, P);
    for (int k = 0; k < NW; ++k) wv[k] = w[k] = 0.0;
    if (E.nf) wave_part_cable(&E, P, t, wv);
    profile_part(&E, P, wv, w, 1);
    return mct_lumped_outputs_w(x, u, w, p, y) ? -4 : 0;
}

int mct_lumped_rk4_w(double *x, const double *u, const double *env, const double *p, double t0,
                     double dt, int nsub) {
    double k1[NX], k2[NX], k3[NX], k4[NX], xt[NX], wv[NW];
    double h = dt / nsub;
    env_t E;
    env_unpack(env, &E);
    for (int s = 0; s < nsub; ++s) {
        double t = t0 + s * h;
        lumped_substep_waves(x, &E, p, t + 0.5 * h, wv);
        if (lumped_fw(x, u, &E, p, t, wv, k1)) return -4;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + 0.5 * h * k1[i];
        if (lumped_fw(xt, u, &E, p, t + 0.5 * h, wv, k2)) return -4;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + 0.5 * h * k2[i];
        if (lumped_fw(xt, u, &E, p, t + 0.5 * h, wv, k3)) return -4;
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + h * k3[i];
        if (lumped_fw(xt, u, &E, p, t + h, wv, k4)) return -4;
        for (int i = 0; i < NX; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        if (!all_finite(x, NX)) return -3;
    }
    return 0;
}

/* ROS2 in the environment. A W-method keeps its order for any W, so W is built from the
   Jacobian of the linear-profile model at e_jac (the profile's speed, gradient and direction at
   the turbine, water velocity frozen: no wave terms); the stages see the profile at their
   positions and the sub-step's wave part. */
int mct_lumped_ros2_w(double *x, const double *u, const double *env, const double *e_jac,
                      const double *p, double t0, double dt, int nsub) {
    static const double gamma = 1.0 + 0.70710678118654752440;
    double W[NX * NX], fu[NX * 3], fe[NX * 3], k1[NX], k2[NX], xt[NX], wv[NW];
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
        lumped_substep_waves(x, &E, p, t + 0.5 * h, wv);
        if (lumped_fw(x, u, &E, p, t, wv, k1)) return -4;
        lu_solve(W, NX, piv, k1);
        for (int i = 0; i < NX; ++i) xt[i] = x[i] + h * k1[i];
        if (lumped_fw(xt, u, &E, p, t + h, wv, k2)) return -4;
        for (int i = 0; i < NX; ++i) k2[i] -= 2.0 * k1[i];
        lu_solve(W, NX, piv, k2);
        for (int i = 0; i < NX; ++i) x[i] += h * (1.5 * k1[i] + 0.5 * k2[i]);
        if (!all_finite(x, NX)) return -3;
    }
    return 0;
}

#endif
