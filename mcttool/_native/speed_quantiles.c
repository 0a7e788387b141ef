/* Quantiles of the speed S = |(u, v)| of two independent Gaussian components.
 *
 * The compiled twin of mcttool.ocean.gp_components._quantiles_numpy: the same orientation,
 * starting point, quadrature rules, safeguarded Halley iteration and stopping rule, one root
 * (cell, probability) at a time (the twin keeps the normal tails this file leaves out beyond
 * SATURATE_Z, below 1e-19). The module docstring of
 * mcttool/ocean/gp_components.py derives the integrals; the Python side computes the rules'
 * nodes and passes them in, so this file holds no tables.
 *
 * For one root: x ~ N(mo, so^2) is the outer component, y ~ N(mi, si^2) the inner one (both
 * means >= 0 by symmetry), and with r = sqrt(s^2 - x^2) and G(r) = P(|y| <= r),
 *   F(s) = E_x[G(r)],  f(s) = F'(s) = E_x[G'(r) s / r],  f'(s) = E_x[G'' s^2/r^2 - G' x^2/r^3]
 * (the "far" rule: Gauss-Hermite nodes of x, used where the kink of G at |x| = s carries no
 * weight, see speed_quantiles), or
 * after x = s sin(theta), r = s cos(theta) on the window of theta where |x - mo| <= L so
 * (the "near" rule: Gauss-Legendre on that window, which removes the kink of G(r) at r = 0):
 *   F = int phi_o(x) G(r) r dtheta,  f = int phi_o(x) G'(r) s dtheta,
 *   f' = int [phi_o'(x) sin(theta) G' s + phi_o G'' cos(theta) s + phi_o G'] dtheta.
 */
#define _GNU_SOURCE
#include <math.h>

#define INV_SQRT_2PI 0.39894228040143267794
#define SQRT_HALF 0.70710678118654752440
#define SATURATE_Z 9.0
/* The stopping tolerance (of the delta-method std) where F is exact: as _EXACT_TOL. */
#define EXACT_TOL 1e-13

typedef struct {
    double F, f, fp;
} Eval;

/* G(r) = Phi(a) - Phi(-b) with a = (r - mi)/si, b = (r + mi)/si, and its first two
 * derivatives in r (isi = 1/si). A normal tail beyond SATURATE_Z (below 1e-19) is left out:
 * Phi is 0 or 1 there and phi 0, to well within the accuracy of the rules. */
static inline void inner(double r, double mi, double isi, double *G, double *Gp, double *Gpp)
{
    double a = (r - mi) * isi, b = (r + mi) * isi;
    double g, gp = 0.0, gpp = 0.0;
    if (a > SATURATE_Z) {
        g = 1.0;
    } else {
        double pa = INV_SQRT_2PI * exp(-0.5 * a * a);
        g = 0.5 * erfc(-a * SQRT_HALF);
        gp = pa;
        gpp = pa * a;
    }
    if (b < SATURATE_Z) {
        double pb = INV_SQRT_2PI * exp(-0.5 * b * b);
        g -= 0.5 * erfc(b * SQRT_HALF);
        gp += pb;
        gpp += pb * b;
    }
    *G = g;
    *Gp = gp * isi;
    *Gpp = -gpp * isi * isi;
}

static Eval eval_far(double s, double mo, double so, double mi, double si, int n,
                     const double *t, const double *w)
{
    Eval e = {0.0, 0.0, 0.0};
    double isi = 1.0 / si;
    for (int k = 0; k < n; ++k) {
        double x = mo + so * t[k];
        double r2 = s * s - x * x;
        if (!(r2 > 0.0))
            continue;                   /* outside the disc: G = 0 */
        double r = sqrt(r2), G, Gp, Gpp;
        inner(r, mi, isi, &G, &Gp, &Gpp);
        double sr = s / r;
        e.F += w[k] * G;
        e.f += w[k] * Gp * sr;
        e.fp += w[k] * (Gpp * sr * sr - Gp * x * x / (r2 * r));
    }
    return e;
}

static Eval eval_near(double s, double mo, double so, double mi, double si, double L,
                      int n, const double *t, const double *w)
{
    Eval e = {0.0, 0.0, 0.0};
    double xa = (mo - L * so) / s, xb = (mo + L * so) / s;
    xa = xa < -1.0 ? -1.0 : (xa > 1.0 ? 1.0 : xa);
    xb = xb < -1.0 ? -1.0 : (xb > 1.0 ? 1.0 : xb);
    double ta = asin(xa), tb = asin(xb);
    double c = 0.5 * (ta + tb), h = 0.5 * (tb - ta);
    double iso = 1.0 / so, isi = 1.0 / si, norm = INV_SQRT_2PI * iso;
    for (int k = 0; k < n; ++k) {
        double th = c + h * t[k];
        double sn, cs;
        sincos(th, &sn, &cs);
        double x = s * sn, r = s * cs;
        double zo = (x - mo) * iso;
        double po = norm * exp(-0.5 * zo * zo);
        double G, Gp, Gpp;
        inner(r, mi, isi, &G, &Gp, &Gpp);
        double wk = h * w[k];
        e.F += wk * po * G * r;
        e.f += wk * po * Gp * s;
        e.fp += wk * po * ((-zo * iso) * sn * Gp * s + Gpp * cs * s + Gp);
    }
    return e;
}

/* Quantiles out[i] of the speed for the probabilities p[i] (0 < p < 1), i < n. The rules:
 * Gauss-Hermite (probabilists') nodes/weights (weights summing to 1) and Gauss-Legendre
 * nodes/weights on [-1, 1]. iters[i] receives the number of evaluations of (F, f, f'). */
void speed_quantiles(int n, const double *mu, const double *su, const double *mv,
                     const double *sv, const double *p, const double *z, double *out,
                     int *iters, int n_gh, const double *gh_t, const double *gh_w, int n_gl,
                     const double *gl_t, const double *gl_w, double L, double D,
                     double d_kink, double d_point, double C, double tol, int max_iter)
{
    for (int i = 0; i < n; ++i) {
        double au = fabs(mu[i]), av = fabs(mv[i]), bu = su[i], bv = sv[i];
        iters[i] = 0;
        if (bu == 0.0 && bv == 0.0) {           /* a certain velocity */
            out[i] = hypot(au, av);
            continue;
        }
        /* The outer component: the smaller std x sqrt(mean^2 + (C std)^2) (see the module
         * docstring); a zero std is always outer, so the inner std is never zero. */
        double ku = bu * hypot(au, C * bu), kv = bv * hypot(av, C * bv);
        double mo, so, mi, si;
        if (ku <= kv) { mo = au; so = bu; mi = av; si = bv; }
        else { mo = av; so = bv; mi = au; si = bu; }
        /* Cumulant sums of S^2 and the Jensen-Solomon start. */
        double u2 = bu * bu, v2 = bv * bv, mu2 = au * au, mv2 = av * av, th[3];
        th[0] = u2 + mu2 + v2 + mv2;
        th[1] = u2 * (u2 + 2.0 * mu2) + v2 * (v2 + 2.0 * mv2);
        th[2] = u2 * u2 * (u2 + 3.0 * mu2) + v2 * v2 * (v2 + 3.0 * mv2);
        double hh = 1.0 - 2.0 * th[0] * th[2] / (3.0 * th[1] * th[1]);
        hh = hh < 0.1 ? 0.1 : (hh > 1.0 ? 1.0 : hh);
        double base = 1.0 + th[1] * hh * (hh - 1.0) / (th[0] * th[0])
                      + z[i] * hh * sqrt(2.0 * th[1]) / th[0];
        if (base < 1e-3)
            base = 1e-3;
        double scale = sqrt(th[1] / (2.0 * th[0]));     /* delta-method std of S */
        double s = fmax(sqrt(th[0] * pow(base, 1.0 / hh)), 0.01 * scale);
        double lo = 0.0, hi = INFINITY, last = INFINITY, reach = scale;
        /* With a known outer component F is exact (one node): solved to rounding. */
        double tol_i = so == 0.0 ? EXACT_TOL : tol;
        for (int it = 0; it < max_iter; ++it) {
            Eval e;
            /* The far rule where the kink of G at |x| = s carries no weight: |x| = s
             * beyond D outer stds, or beyond d_kink with the kink's point (s, 0) beyond
             * d_point stds of the mean (mo, mi) (G' there is ~ exp(-(mi/si)^2 / 2)). */
            double lin = (s - mo) / so;
            if (so == 0.0 || lin >= D || (lin >= d_kink && hypot(lin, mi / si) >= d_point))
                e = eval_far(s, mo, so, mi, si, n_gh, gh_t, gh_w);
            else
                e = eval_near(s, mo, so, mi, si, L, n_gl, gl_t, gl_w);
            iters[i] = it + 1;
            double g = e.F - p[i];
            if (g < 0.0) lo = s; else hi = s;
            double den = 2.0 * e.f * e.f - g * e.fp, step;
            if (e.f > 0.0 && den > 0.0)
                step = -2.0 * g * e.f / den;        /* Halley */
            else if (e.f > 0.0)
                step = -g / e.f;                    /* Newton */
            else
                step = NAN;
            double s_new = s + step;
            int inside = s_new > lo && s_new < hi;
            /* Converged when the Newton estimate of the distance to the root, or the
             * bracket, is below tol delta-method stds: the Halley step from there is taken
             * (a small Halley step alone is not convergence: in a flat tail it is bounded by
             * the curvature, not by the distance). */
            int done = (e.f > 0.0 && fabs(g) <= tol_i * scale * e.f) || hi - lo <= tol_i * scale;
            /* Outside the bracket, or not half the last step (a tail, where F is flat):
             * widen by a doubling reach while one side is open, else bisect. */
            if (!(inside && (done || fabs(step) <= 0.5 * last))) {
                if (isinf(hi))
                    s_new = s + reach;
                else if (lo == 0.0)
                    s_new = fmax(0.5 * hi, hi - reach);
                else
                    s_new = 0.5 * (lo + hi);
                reach *= 2.0;
            }
            last = fabs(s_new - s);
            s = s_new;
            if (done && (inside || hi - lo <= tol_i * scale))
                break;
        }
        out[i] = s;
    }
}
