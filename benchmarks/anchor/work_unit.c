/* The C anchor of benchmarks/ensemble.py: issue 23's work unit written by hand in plain C99.
 *
 * The work unit is case 3 as heli2dof runs it with controller.do_input = "applied"
 * (sweeps/benchmark_case3.toml): the continuous loop, RK4 at dt, the true plant (3)-(4) with the
 * saturation (8), the proposed controller (barrier (18) with the time shift (16), virtual
 * control (38), DSC filter (40), law (45), RBF network (12)/(46) with the diagonal-centre
 * two-exponential basis, disturbance observer (25)-(26) fed the saturated input), the reference
 * and disturbance of Section IV, and the constraint's margin bookkeeping. Every formula follows
 * heli2dof's numba sources operation for operation (src/heli2dof/sim/loop.py, controllers/
 * backstepping.py, approximators.py, observer.py, model/), so that the build without
 * -ffast-math and with -ffp-contract=off (numba fuses no multiply-add) gives heli2dof's
 * arithmetic, and the fast builds differ only by rounding.
 *
 * One source, two shapes: LANES runs advance together, every array laid out [slot][lane] with
 * the lane innermost, and each stage is a `#pragma omp simd` loop over the lanes (with
 * -O3 -march=... -ffast-math -fopenmp-simd gcc calls glibc's libmvec for sin, cos, tan, tanh
 * and exp). LANES = 1 is the scalar anchor: one run at a time.
 *
 * The numbers come from outside: the slot names from heli2dof_layout.h (written by
 * benchmarks/ensemble.py from heli2dof.layout and the EV_* codes), the parameter vectors of
 * every run from a binary file written from heli2dof's own composed vectors. Only the work
 * unit's structure is supported (no actuator lag or DAC, linear thrust without dead zone,
 * the time-shift barrier with the RBF network and the observer); ensemble.py refuses others.
 *
 * Usage: work_unit PARAMS OUT. PARAMS, float64: n_runs, n_total, record_every, n_state, n_p,
 * dt, then per run plant_true, env, ap, ref, con, p, y0. OUT, float64 per run: event, step,
 * amount, rows recorded, sum of e11^2 and of e12^2 over the recorded rows, acc, final y.
 * Prints the wall and CPU time of the simulation (reading and writing excluded).
 */
#define _POSIX_C_SOURCE 199309L /* clock_gettime */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "heli2dof_layout.h"

#ifndef M_PI /* C99 leaves it out; math.pi */
#define M_PI 3.14159265358979323846
#endif

#ifndef LANES
#define LANES 1
#endif

#define L LANES
#define AT(a, k) ((a)[(k) * L + l]) /* slot k of lane l of a [slot][lane] array */
#define OUT_HEAD (6 + N_ACC)        /* event, step, amount, rows, sum e11^2, sum e12^2, acc */

/* A non-finite test that -ffast-math (finite-math-only) cannot fold away: the exponent bits. */
static inline int finite_bits(double x) {
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    return (u & 0x7ff0000000000000ULL) != 0x7ff0000000000000ULL;
}

/* Python's min(a, b): the first of two equal values. */
static inline double pymin(double a, double b) { return b < a ? b : a; }

#define MAX_NODES 64

/* One group of LANES runs: their vectors, [slot][lane]. */
typedef struct {
    int n_state, n_p, nodes;
    int uniform_shift; /* every lane has the same T_x, T_y and order 2 (m = 2) */
    int uniform_time;  /* every lane has the same reference and constraint vectors (heli2dof's
                        * batched loop then computes the time terms once: so does the anchor) */
    double *plant, *env, *ref, *con, *p;
    const double *centres; /* [node][dim], the same in every run (ensemble.py checks): the direct basis only */
} Group;

/* What one evaluation of the right-hand side leaves per lane: the law's intermediate values
 * between its two halves, the recorded errors and margins, and the event. */
typedef struct {
    double z1[L], z2[L], m1[L], m2[L], amount[L];
    double xd1[L], xd2[L], xdd1[L], xdd2[L];
    double b1[L], b2[L], n11[L], n12[L], n21[L], n22[L], c1[L], c2[L], e21[L], e22[L], dam1[L], dam2[L];
    double sth[L], cth[L], bs[L], bc[L], om[L], om_dot[L], hq[L], r[L], ratio[L], wh1[L], wh2[L], g1[L], g2[L];
    double h[MAX_NODES * L]; /* H(X), [node][lane] */
    /* the event code and two flags, as doubles: an int among the doubles would halve gcc's vector
     * width for the whole lane loop (its lanes are counted in the narrowest type) */
    double ev[L], direct[L], bad[L];
} Eval;

/* rbf_basis (12) for lane l, the direct form: where the two-exponential form would under- or
 * overflow (approximators.rbf_basis_diagonal). */
static void rbf_direct(const Group *g, const double *y, const Eval *o, int l, double *h) {
    double x[NET_DIM];
    x[NET_THETA] = AT(y, XP_THETA);
    x[NET_PSI] = AT(y, XP_PSI);
    x[NET_THETA_DOT] = AT(y, XP_THETA_DOT);
    x[NET_PSI_DOT] = AT(y, XP_PSI_DOT);
    x[NET_XD1] = o->xd1[l];
    x[NET_XD2] = o->xd2[l];
    x[NET_XD_DOT1] = o->xdd1[l];
    x[NET_XD_DOT2] = o->xdd2[l];
    for (int q = 0; q < g->nodes; ++q) {
        double acc = 0.0;
        for (int i = 0; i < NET_DIM; ++i) {
            double d = x[i] - g->centres[q * NET_DIM + i];
            acc += d * d;
        }
        h[q * L + l] = exp(-acc / g->p[P_VARIANCE * L + l]);
    }
}

/* omega (16) and its rate for lane l, the reading of NOTES 1.1 (model/time_shift.py); the
 * powers (r^n, r^(n-1)) by products for the usual n = 4. */
static inline void shift_lane(const double *con, int l, double t, double *om, double *om_dot) {
    double tx = AT(con, CON_TX), ty = AT(con, CON_TY), n = 2.0 * AT(con, CON_ORDER), rn, rn1;
    if (t < tx) {
        double tn = tan(M_PI * (tx - t) / (2.0 * tx));
        double r = tn / AT(con, CON_MU1);
        if (n == 4.0) { rn1 = r * r * r; rn = rn1 * r; } else { rn = pow(r, n); rn1 = pow(r, n - 1.0); }
        double w = exp(-0.5 * rn);
        double dtan = -(1.0 + tn * tn) * M_PI / (2.0 * tx);
        int zero = tn > 1e15 || w == 0.0; /* at t = 0 tan(pi/2) is finite in floating point */
        *om = zero ? 0.0 : w;
        *om_dot = zero ? 0.0 : -w * 0.5 * n * rn1 / AT(con, CON_MU1) * dtan;
    } else if (t < ty) {
        *om = 1.0;
        *om_dot = 0.0;
    } else {
        double r = (t - ty) / AT(con, CON_MU2);
        if (n == 4.0) { rn1 = r * r * r; rn = rn1 * r; } else { rn = pow(r, n); rn1 = pow(r, n - 1.0); }
        double w = exp(-0.5 * rn);
        *om = w;
        *om_dot = w == 0.0 ? 0.0 : -w * 0.5 * n * rn1 / AT(con, CON_MU2);
    }
}

/* omega and its rate for every lane. When every lane takes the same branch of (16) (the same
 * T_x, T_y and m = 2: the lane loop then has no control flow gcc cannot vectorise) the branch is
 * chosen once; otherwise lane by lane. */
static void time_shift(const Group *g, double t, Eval *o) {
    const double *con = g->con;
    if (!g->uniform_shift) {
        for (int l = 0; l < L; ++l) shift_lane(con, l, t, &o->om[l], &o->om_dot[l]);
        return;
    }
    if (t < con[CON_TX * L]) {
#pragma omp simd
        for (int l = 0; l < L; ++l) {
            double tx = AT(con, CON_TX), n = 4.0;
            double tn = tan(M_PI * (tx - t) / (2.0 * tx));
            double r = tn / AT(con, CON_MU1);
            double rn1 = r * r * r, rn = rn1 * r;
            double w = exp(-0.5 * rn);
            double dtan = -(1.0 + tn * tn) * M_PI / (2.0 * tx);
            int zero = tn > 1e15 || w == 0.0;
            o->om[l] = zero ? 0.0 : w;
            o->om_dot[l] = zero ? 0.0 : -w * 0.5 * n * rn1 / AT(con, CON_MU1) * dtan;
        }
    } else if (t < con[CON_TY * L]) {
        for (int l = 0; l < L; ++l) { o->om[l] = 1.0; o->om_dot[l] = 0.0; }
    } else {
#pragma omp simd
        for (int l = 0; l < L; ++l) {
            double n = 4.0, r = (t - AT(con, CON_TY)) / AT(con, CON_MU2);
            double rn1 = r * r * r, rn = rn1 * r;
            double w = exp(-0.5 * rn);
            o->om[l] = w;
            o->om_dot[l] = w == 0.0 ? 0.0 : -w * 0.5 * n * rn1 / AT(con, CON_MU2);
        }
    }
}

/* The reference (Section IV), omega (16) and the bounds' sine and cosine for lanes 0 .. n - 1. */
static void time_terms_lanes(const Group *g, double t, Eval *o, int n) {
    const double *ref = g->ref, *con = g->con;
#pragma omp simd
    for (int l = 0; l < n; ++l) o->bs[l] = sin(AT(con, CON_FREQ) * t);
#pragma omp simd
    for (int l = 0; l < n; ++l) o->bc[l] = cos(AT(con, CON_FREQ) * t) * AT(con, CON_FREQ);
#pragma omp simd
    for (int l = 0; l < n; ++l) {
        double k = AT(ref, REF_STEEPNESS), a = AT(ref, REF_AMPLITUDE), b = AT(ref, REF_OFFSET);
        double t1 = tanh(k * (t - AT(ref, REF_TX))), t2 = tanh(k * (t - AT(ref, REF_TY)));
        double q1 = 1.0 - t1 * t1, q2 = 1.0 - t2 * t2;
        double s = a * (t1 + t2), ds = a * k * (q1 + q2);
        double sn = sin(t), cs = cos(t);
        o->xd1[l] = s * sn + b * cs;
        o->xd2[l] = s * cs + b * sn;
        o->xdd1[l] = ds * sn + s * cs - b * sn;
        o->xdd2[l] = ds * cs - s * sn + b * cs;
    }
}

/* What the observation takes from time alone, for every lane: computed for lane 0 and copied
 * when every lane shares the reference and constraint vectors, else lane by lane. */
static void time_terms(const Group *g, double t, Eval *o) {
    if (!g->uniform_time) {
        time_shift(g, t, o);
        time_terms_lanes(g, t, o, L);
        return;
    }
    shift_lane(g->con, 0, t, &o->om[0], &o->om_dot[0]);
    time_terms_lanes(g, t, o, 1);
    for (int l = 1; l < L; ++l) {
        o->om[l] = o->om[0]; o->om_dot[l] = o->om_dot[0]; o->bs[l] = o->bs[0]; o->bc[l] = o->bc[0];
        o->xd1[l] = o->xd1[0]; o->xd2[l] = o->xd2[0]; o->xdd1[l] = o->xdd1[0]; o->xdd2[l] = o->xdd2[0];
    }
}

/* First half of the loop's right-hand side for every lane: observe (reference, time shift,
 * bounds, margins), the barrier's domain, the nominal B and N, the barrier (18) and its partials
 * (33), the virtual control (38), e2 (23), the DSC filter (40) and H(X) of (12). */
static void rhs_head(const Group *g, double t, const double *y, Eval *o) {
    const double *p = g->p, *con = g->con;
    const int nodes = g->nodes;
    time_terms(g, t, o);
    /* sin and cos of one argument in one loop become sincos, which gcc does not vectorise: one
     * loop each (the true plant below reuses sin and cos of the pitch: the same values) */
#pragma omp simd
    for (int l = 0; l < L; ++l) o->sth[l] = sin(AT(y, XP_THETA));
#pragma omp simd
    for (int l = 0; l < L; ++l) o->cth[l] = cos(AT(y, XP_THETA));
#pragma omp simd
    for (int l = 0; l < L; ++l) {
        double th = AT(y, XP_THETA), ps = AT(y, XP_PSI), thd = AT(y, XP_THETA_DOT), psd = AT(y, XP_PSI_DOT);
        double xd1 = o->xd1[l], xd2 = o->xd2[l], xdd1 = o->xdd1[l], xdd2 = o->xdd2[l];
        double om = o->om[l], om_dot = o->om_dot[l];
        /* bounds Q = a + b sin(f t) and their rates (time_shift.constraint_bounds) */
        double bs = o->bs[l], bc = o->bc[l];
        double qf1 = AT(con, CON_QF_A1) + AT(con, CON_QF_B1) * bs, qf1d = AT(con, CON_QF_B1) * bc;
        double qf2 = AT(con, CON_QF_A2) + AT(con, CON_QF_B2) * bs, qf2d = AT(con, CON_QF_B2) * bc;
        double qg1 = AT(con, CON_QG_A1) + AT(con, CON_QG_B1) * bs, qg1d = AT(con, CON_QG_B1) * bc;
        double qg2 = AT(con, CON_QG_A2) + AT(con, CON_QG_B2) * bs, qg2d = AT(con, CON_QG_B2) * bc;
        double z1 = th - xd1, z2 = ps - xd2;
        double th1 = om * z1, th2 = om * z2;
        double m1 = pymin(qf1 - th1, th1 + qg1), m2 = pymin(qf2 - th2, th2 + qg2); /* barrier_margin */
        o->z1[l] = z1;
        o->z2[l] = z2;
        o->m1[l] = m1;
        o->m2[l] = m2;
        /* a non-finite state is a divergence; the law cannot act outside its barrier's domain */
        double ev = EV_OK, amount = 0.0;
        if (!(finite_bits(m1) && finite_bits(m2))) ev = EV_DIVERGED;
        else if (!(m1 > 0.0)) { ev = EV_VIOLATED_PITCH; amount = -m1; }
        else if (!(m2 > 0.0)) { ev = EV_VIOLATED_YAW; amount = -m2; }
        o->ev[l] = ev;
        o->amount[l] = amount;
        /* nominal B (6) and N (7) (plant.plant_terms) */
        double sth = o->sth[l], cth = o->cth[l];
        double mv = AT(p, P_PLANT + MV), la = AT(p, P_PLANT + LA);
        double ml2 = mv * la * la;
        double jp = AT(p, P_PLANT + TPP) + ml2, jy = AT(p, P_PLANT + TYY) + ml2 * cth * cth;
        o->b1[l] = (-mv * AT(p, P_PLANT + GV) * la * cth - AT(p, P_PLANT + DPP) * thd - ml2 * psd * psd * sth * cth) / jp;
        o->b2[l] = (-AT(p, P_PLANT + DYY) * psd + 2.0 * ml2 * thd * psd * sth * cth) / jy;
        o->n11[l] = AT(p, P_PLANT + LFF) / jp;
        o->n12[l] = AT(p, P_PLANT + LFD) / jp;
        o->n21[l] = AT(p, P_PLANT + LDF) / jy;
        o->n22[l] = AT(p, P_PLANT + LDD) / jy;
        /* barrier (18), partials (33), virtual control (38); the law cancels beta e1 (45) */
        double den1 = (qg1 + th1) * (qf1 - th1), den2 = (qg2 + th2) * (qf2 - th2);
        double e11 = qf1 * qg1 * z1 / den1, e12 = qf2 * qg2 * z2 / den2;
        double dd1 = den1 * den1, dd2 = den2 * den2;
        double be1 = qf1 * qg1 * (qf1 * qg1 + th1 * th1) / dd1, be2 = qf2 * qg2 * (qf2 * qg2 + th2 * th2) / dd2;
        double ep1 = -qf1 * qg1 * z1 * z1 * (qf1 - qg1 - 2.0 * th1) / dd1;
        double ep2 = -qf2 * qg2 * z2 * z2 * (qf2 - qg2 - 2.0 * th2) / dd2;
        double ps1 = qg1 * th1 * z1 * (qg1 + th1) / dd1, ps2 = qg2 * th2 * z2 * (qg2 + th2) / dd2;
        double ga1 = qf1 * th1 * z1 * (qf1 - th1) / dd1, ga2 = qf2 * th2 * z2 * (qf2 - th2) / dd2;
        double al1 = -(AT(p, P_K1_1) * e11 + ep1 * om_dot - ps1 * qf1d + ga1 * qg1d) / be1 + xdd1;
        double al2 = -(AT(p, P_K1_2) * e12 + ep2 * om_dot - ps2 * qf2d + ga2 * qg2d) / be2 + xdd2;
        o->c1[l] = be1 * e11;
        o->c2[l] = be2 * e12;
        o->e21[l] = thd - al1;
        o->e22[l] = psd - al2;
        double tau = AT(p, P_TAU);
        o->dam1[l] = (al1 - AT(y, N_PLANT_STATE + XC_ALPHA_M1)) / tau;
        o->dam2[l] = (al2 - AT(y, N_PLANT_STATE + XC_ALPHA_M2)) / tau;
        /* H(X), X = [x1, x2, x_d, x_d'] (NOTES 1.8), centres on the diagonal: two exponentials */
        double sa = th * th, ss = th;
        sa += ps * ps; ss += ps;
        sa += thd * thd; ss += thd;
        sa += psd * psd; ss += psd;
        sa += xd1 * xd1; ss += xd1;
        sa += xd2 * xd2; ss += xd2;
        sa += xdd1 * xdd1; ss += xdd1;
        sa += xdd2 * xdd2; ss += xdd2;
        double v0 = AT(p, P_V0), dv = AT(p, P_DV), var = AT(p, P_VARIANCE), ratio = AT(p, P_RATIO);
        double v_end = v0 + (nodes - 1) * dv;
        double e0 = -(sa - 2.0 * v0 * ss + NET_DIM * v0 * v0) / var;
        double e_end = -(sa - 2.0 * v_end * ss + NET_DIM * v_end * v_end) / var;
        double lr = (2.0 * dv * ss - NET_DIM * dv * (2.0 * v0 + dv)) / var;
        o->direct[l] = e0 < -600.0 || e_end < -600.0 || fabs(lr) > 600.0 ? 1.0 : 0.0;
        o->hq[l] = exp(e0);
        o->r[l] = exp(lr);
        o->ratio[l] = ratio;
    }
    for (int q = 0; q < nodes; ++q) {
#pragma omp simd
        for (int l = 0; l < L; ++l) {
            o->h[q * L + l] = o->hq[l];
            o->hq[l] *= o->r[l];
            o->r[l] *= o->ratio[l];
        }
    }
}

/* Second half for every lane: the network's output W^T H and the adaptive law (46), the observer
 * (25)-(26) fed the saturated input, the control law (45), then the true plant (3)-(4) with the
 * saturation (8) and the disturbance of Section IV (loop.plant_rhs; no lag, DAC or thrust map). */
static void rhs_tail(const Group *g, double t, const double *y, double *dy, Eval *o) {
    const double *p = g->p, *pl = g->plant, *env = g->env;
    const int nodes = g->nodes;
    const double *w = y + (N_PLANT_STATE + XC_W) * L;
    double *dw = dy + (N_PLANT_STATE + XC_W) * L;
    for (int l = 0; l < L; ++l) { o->wh1[l] = 0.0; o->wh2[l] = 0.0; }
    for (int q = 0; q < nodes; ++q) { /* W^T H (approximators.network_output) */
#pragma omp simd
        for (int l = 0; l < L; ++l) {
            o->wh1[l] += w[(2 * q) * L + l] * o->h[q * L + l];
            o->wh2[l] += w[(2 * q + 1) * L + l] * o->h[q * L + l];
        }
    }
#pragma omp simd
    for (int l = 0; l < L; ++l) {
        double thd = AT(y, XP_THETA_DOT), psd = AT(y, XP_PSI_DOT);
        double wh1 = o->wh1[l], wh2 = o->wh2[l];
        double md1 = AT(p, P_MD1), md2 = AT(p, P_MD2);
        double e21 = o->e21[l], e22 = o->e22[l];
        o->g1[l] = e21 / md1;
        o->g2[l] = e22 / md2;
        double dh1 = AT(y, N_PLANT_STATE + XC_VARRHO1) + md1 * thd; /* (25) */
        double dh2 = AT(y, N_PLANT_STATE + XC_VARRHO2) + md2 * psd;
        double b1 = o->b1[l], b2 = o->b2[l], n11 = o->n11[l], n12 = o->n12[l], n21 = o->n21[l], n22 = o->n22[l];
        double r1 = -b1 - wh1 / md1 - o->c1[l] - dh1 + o->dam1[l] - AT(p, P_K2_1) * e21; /* (45) */
        double r2 = -b2 - wh2 / md2 - o->c2[l] - dh2 + o->dam2[l] - AT(p, P_K2_2) * e22;
        double det = n11 * n22 - n12 * n21;
        double u1 = (n22 * r1 - n12 * r2) / det, u2 = (n11 * r2 - n21 * r1) / det;
        double umin1 = AT(env, ENV_UMIN1), umin2 = AT(env, ENV_UMIN2);
        double umax1 = AT(env, ENV_UMAX1), umax2 = AT(env, ENV_UMAX2);
        double su1 = u1 > umax1 ? umax1 : (u1 < umin1 ? umin1 : u1); /* (8) */
        double su2 = u2 > umax2 ? umax2 : (u2 < umin2 ? umin2 : u2);
        double uo1 = AT(p, P_DO_INPUT) == 0.0 ? u1 : su1, uo2 = AT(p, P_DO_INPUT) == 0.0 ? u2 : su2;
        AT(dy, N_PLANT_STATE + XC_VARRHO1) = -md1 * (b1 + (n11 * uo1 + n12 * uo2) + dh1) - wh1 + e21; /* (26) */
        AT(dy, N_PLANT_STATE + XC_VARRHO2) = -md2 * (b2 + (n21 * uo1 + n22 * uo2) + dh2) - wh2 + e22;
        AT(dy, N_PLANT_STATE + XC_ALPHA_M1) = o->dam1[l];
        AT(dy, N_PLANT_STATE + XC_ALPHA_M2) = o->dam2[l];
        /* the true plant */
        double sth = o->sth[l], cth = o->cth[l];
        double mv = AT(pl, MV), la = AT(pl, LA);
        double ml2 = mv * la * la;
        double jp = AT(pl, TPP) + ml2, jy = AT(pl, TYY) + ml2 * cth * cth;
        double tb1 = (-mv * AT(pl, GV) * la * cth - AT(pl, DPP) * thd - ml2 * psd * psd * sth * cth) / jp;
        double tb2 = (-AT(pl, DYY) * psd + 2.0 * ml2 * thd * psd * sth * cth) / jy;
        double ph = AT(env, ENV_DIST_PHASE), sc = AT(env, ENV_DIST_SCALE);
        double d1 = -0.2 * sin(0.6 * t + 0.4 + ph);
        double d2 = -0.2 * sin(0.6 * t + 0.2 + ph) + 0.1 * cos(0.4 * t + ph);
        d1 = sc * d1;
        d2 = sc * d2;
        AT(dy, XP_THETA) = thd;
        AT(dy, XP_PSI) = psd;
        AT(dy, XP_THETA_DOT) = tb1 + AT(pl, LFF) / jp * su1 + AT(pl, LFD) / jp * su2 + d1;
        AT(dy, XP_PSI_DOT) = tb2 + AT(pl, LDF) / jy * su1 + AT(pl, LDD) / jy * su2 + d2;
        AT(dy, XP_V1) = 0.0;
        AT(dy, XP_V2) = 0.0;
        /* the recorded row must be finite (loop._all_finite): u and its consequences carry any NaN */
        o->bad[l] = finite_bits(u1) && finite_bits(u2) && finite_bits(AT(dy, N_PLANT_STATE + XC_VARRHO1))
                    && finite_bits(AT(dy, N_PLANT_STATE + XC_VARRHO2)) && finite_bits(d2) ? 0.0 : 1.0;
    }
    for (int q = 0; q < nodes; ++q) { /* (46): W' = gain (H e2^T M_D^-1 - sigma W) */
#pragma omp simd
        for (int l = 0; l < L; ++l) {
            double gain = AT(p, P_GAIN_W), sigma = AT(p, P_SIGMA_W), hq = o->h[q * L + l];
            dw[(2 * q) * L + l] = gain * (hq * o->g1[l] - sigma * w[(2 * q) * L + l]);
            dw[(2 * q + 1) * L + l] = gain * (hq * o->g2[l] - sigma * w[(2 * q + 1) * L + l]);
        }
    }
}

static void rhs(const Group *g, double t, const double *y, double *dy, Eval *o) {
    rhs_head(g, t, y, o);
    for (int l = 0; l < L; ++l)
        if (o->direct[l] != 0.0) rbf_direct(g, y, o, l, o->h);
    rhs_tail(g, t, y, dy, o);
}

/* Per-lane bookkeeping of a group's run. */
typedef struct {
    int alive[L];
    double ev[L], step[L], amount[L], rows[L], sum1[L], sum2[L], acc[N_ACC * L];
} Book;

static void stop(Book *bk, int l, int ev, long step, double amount) {
    bk->alive[l] = 0;
    bk->ev[l] = ev;
    bk->step[l] = (double)step;
    bk->amount[l] = amount;
}

/* loop._track_violation: the worst amount by which omega z1 left the tube, and over [T_x, T_y)
 * (where omega = 1) the worst violation and the first time of one. */
static void track(Book *bk, const Group *g, int l, double t, double m1, double m2) {
    double *acc = bk->acc;
    if (-m1 > AT(acc, ACC_TUBE1)) AT(acc, ACC_TUBE1) = -m1;
    if (-m2 > AT(acc, ACC_TUBE2)) AT(acc, ACC_TUBE2) = -m2;
    const double *con = g->con;
    if (AT(con, CON_TX) <= t && t < AT(con, CON_TY)) {
        double v[2] = {-m1, -m2};
        for (int a = 0; a < N_AXES; ++a) {
            if (v[a] > AT(acc, ACC_WINDOW + a)) AT(acc, ACC_WINDOW + a) = v[a];
            if (v[a] >= 0.0 && AT(acc, ACC_FIRST + a) < 0.0) AT(acc, ACC_FIRST + a) = t;
        }
    }
}

/* Step i's first stage for every live lane (loop.integrate_continuous): the rig's range, the
 * events of the evaluation, the margins' bookkeeping and the recorded errors. */
static void first_stage(const Group *g, Book *bk, const Eval *o, const double *y, long i, double t, long every) {
    for (int l = 0; l < L; ++l) {
        if (!bk->alive[l]) continue;
        const double *env = g->env;
        double th = AT(y, XP_THETA), ps = AT(y, XP_PSI);
        if (finite_bits(th) && !(AT(env, ENV_PITCH_MIN) <= th && th <= AT(env, ENV_PITCH_MAX))) {
            stop(bk, l, EV_RANGE_PITCH, i, th);
            continue;
        }
        if (finite_bits(ps) && !(AT(env, ENV_YAW_MIN) <= ps && ps <= AT(env, ENV_YAW_MAX))) {
            stop(bk, l, EV_RANGE_YAW, i, ps);
            continue;
        }
        if (o->ev[l] == EV_DIVERGED) { stop(bk, l, EV_DIVERGED, i, 0.0); continue; }
        track(bk, g, l, t, o->m1[l], o->m2[l]);
        if (o->ev[l] != EV_OK) { stop(bk, l, (int)o->ev[l], i, o->amount[l]); continue; }
        if (o->bad[l] != 0.0) { stop(bk, l, EV_DIVERGED, i, 0.0); continue; }
        if (i % every == 0) {
            bk->rows[l] += 1.0;
            bk->sum1[l] += o->z1[l] * o->z1[l];
            bk->sum2[l] += o->z2[l] * o->z2[l];
        }
    }
}

/* A later stage's event ends the lane's step (the first such stage counts). */
static void later_stage(const Group *g, Book *bk, const Eval *o, int *stage_ev, long i, double t_end) {
    for (int l = 0; l < L; ++l) {
        if (!bk->alive[l] || stage_ev[l] != EV_OK || o->ev[l] == EV_OK) continue;
        stage_ev[l] = (int)o->ev[l];
        if (o->ev[l] == EV_DIVERGED) {
            stop(bk, l, EV_DIVERGED, i + 1, 0.0);
        } else { /* an intermediate stage left the domain: the step crosses the barrier */
            track(bk, g, l, t_end, o->m1[l], o->m2[l]);
            stop(bk, l, (int)o->ev[l], i + 1, o->amount[l]);
        }
    }
}

/* After RK4 stage `stage` (1 to 3) with rate k: the weighted sum ks = k1 + 2 k2 + 2 k3 so far
 * (heli2dof's order of the sums, ((k1 + 2 k2) + 2 k3) + k4) and the next stage's state
 * yt = y + c k, in one pass: four vectors of the state's length in the workspace, not six. */
static void stage_update(int n, int stage, const double *y, const double *k, double c, double *ks, double *yt) {
    for (int j = 0; j < n; ++j) {
#pragma omp simd
        for (int l = 0; l < L; ++l) {
            double kj = k[j * L + l];
            ks[j * L + l] = stage == 1 ? kj : ks[j * L + l] + 2.0 * kj;
            yt[j * L + l] = y[j * L + l] + c * kj;
        }
    }
}

/* RK4 at dt from step 0 to n_total, the final state evaluated too: y (n_state x L) in place. */
static void run_group(const Group *g, Book *bk, double *y, long n_total, long every, double dt, double *ws) {
    const int n = g->n_state;
    double *k = ws, *ks = k + n * L, *yt = ks + n * L;
    static Eval o;
    int stage_ev[L];
    for (long i = 0; i <= n_total; ++i) {
        double t = i * dt;
        rhs(g, t, y, k, &o);
        first_stage(g, bk, &o, y, i, t, every);
        int any = 0;
        for (int l = 0; l < L; ++l) { any |= bk->alive[l]; stage_ev[l] = EV_OK; }
        if (!any || i == n_total) break;
        stage_update(n, 1, y, k, 0.5 * dt, ks, yt);
        rhs(g, t + 0.5 * dt, yt, k, &o);
        later_stage(g, bk, &o, stage_ev, i, t + dt);
        stage_update(n, 2, y, k, 0.5 * dt, ks, yt);
        rhs(g, t + 0.5 * dt, yt, k, &o);
        later_stage(g, bk, &o, stage_ev, i, t + dt);
        stage_update(n, 3, y, k, dt, ks, yt);
        rhs(g, t + dt, yt, k, &o);
        later_stage(g, bk, &o, stage_ev, i, t + dt);
        double ok[L]; /* 1 while the lane's new state is finite (a double: see Eval) */
        for (int l = 0; l < L; ++l) ok[l] = 1.0;
        for (int j = 0; j < n; ++j) {
#pragma omp simd
            for (int l = 0; l < L; ++l) {
                double v = y[j * L + l] + dt / 6.0 * (ks[j * L + l] + k[j * L + l]);
                yt[j * L + l] = v;
                ok[l] = finite_bits(v) ? ok[l] : 0.0;
            }
        }
        for (int l = 0; l < L; ++l)
            if (bk->alive[l] && ok[l] == 0.0) stop(bk, l, EV_DIVERGED, i + 1, 0.0);
        for (int j = 0; j < n; ++j) {
#pragma omp simd
            for (int l = 0; l < L; ++l)
                if (bk->alive[l]) y[j * L + l] = yt[j * L + l];
        }
    }
    for (int l = 0; l < L; ++l)
        if (bk->alive[l]) stop(bk, l, EV_OK, n_total, 0.0);
}

static double *read_all(const char *path, long *count) {
    FILE *f = fopen(path, "rb");
    if (!f) { perror(path); exit(2); }
    fseek(f, 0, SEEK_END);
    long bytes = ftell(f);
    fseek(f, 0, SEEK_SET);
    double *d = malloc(bytes);
    if (!d || fread(d, 1, bytes, f) != (size_t)bytes) { fprintf(stderr, "%s: cannot read\n", path); exit(2); }
    fclose(f);
    *count = bytes / (long)sizeof(double);
    return d;
}

/* Transpose lane l's vector of length n into slot-major group storage. */
static void put(double *dst, const double *src, int n, int l) {
    for (int k = 0; k < n; ++k) dst[k * L + l] = src[k];
}

int main(int argc, char **argv) {
    if (argc != 3) { fprintf(stderr, "usage: %s PARAMS OUT\n", argv[0]); return 2; }
    long count;
    double *d = read_all(argv[1], &count);
    long n_runs = (long)d[0], n_total = (long)d[1], every = (long)d[2];
    int n_state = (int)d[3], n_p = (int)d[4];
    double dt = d[5];
    int nodes = (n_state - N_PLANT_STATE - XC_W) / N_AXES;
    long per_run = N_PLANT_PARAMS + N_ENV_PARAMS + N_AP + N_REF_PARAMS + N_CON_PARAMS + n_p + n_state;
    if (count != 6 + n_runs * per_run || nodes > MAX_NODES || n_p != P_CENTRES + nodes * NET_DIM) {
        fprintf(stderr, "%s: not a parameter file of this work unit (%ld values)\n", argv[1], count);
        return 2;
    }
    Group g = {n_state, n_p, nodes, 0, 0, malloc(sizeof(double) * N_PLANT_PARAMS * L),
               malloc(sizeof(double) * N_ENV_PARAMS * L), malloc(sizeof(double) * N_REF_PARAMS * L),
               malloc(sizeof(double) * N_CON_PARAMS * L), malloc(sizeof(double) * P_CENTRES * L), NULL};
    double *y = malloc(sizeof(double) * n_state * L), *ws = malloc(sizeof(double) * 3 * n_state * L);
    long out_width = OUT_HEAD + n_state;
    double *out = malloc(sizeof(double) * out_width * n_runs);
    struct timespec t0, t1, c0, c1;
    double wall = 0.0, cpu = 0.0;
    for (long r0 = 0; r0 < n_runs; r0 += L) {
        Book bk;
        memset(&bk, 0, sizeof bk);
        for (int l = 0; l < L; ++l) {
            long r = r0 + l < n_runs ? r0 + l : r0; /* a short last group repeats its first run */
            const double *v = d + 6 + r * per_run;
            put(g.plant, v, N_PLANT_PARAMS, l); v += N_PLANT_PARAMS;
            put(g.env, v, N_ENV_PARAMS, l); v += N_ENV_PARAMS;
            v += N_AP; /* checked zero by ensemble.py: no lag, no DAC */
            put(g.ref, v, N_REF_PARAMS, l); v += N_REF_PARAMS;
            put(g.con, v, N_CON_PARAMS, l); v += N_CON_PARAMS;
            put(g.p, v, P_CENTRES, l);
            if (l == 0) g.centres = v + P_CENTRES;
            v += n_p;
            put(y, v, n_state, l);
            bk.alive[l] = 1;
            for (int a = 0; a < N_AXES; ++a) {
                bk.acc[(ACC_WINDOW + a) * L + l] = ACC_WINDOW_NONE;
                bk.acc[(ACC_FIRST + a) * L + l] = -1.0;
            }
        }
        g.uniform_shift = 1;
        g.uniform_time = 1;
        for (int l = 0; l < L; ++l) {
            for (int k = 0; k < N_REF_PARAMS; ++k) g.uniform_time &= g.ref[k * L + l] == g.ref[k * L];
            for (int k = 0; k < N_CON_PARAMS; ++k) g.uniform_time &= g.con[k * L + l] == g.con[k * L];
        }
        for (int l = 0; l < L; ++l)
            g.uniform_shift &= g.con[CON_TX * L + l] == g.con[CON_TX * L] && g.con[CON_TY * L + l] == g.con[CON_TY * L]
                               && g.con[CON_ORDER * L + l] == 2.0;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c0);
        run_group(&g, &bk, y, n_total, every, dt, ws);
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c1);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        wall += (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
        cpu += (c1.tv_sec - c0.tv_sec) + 1e-9 * (c1.tv_nsec - c0.tv_nsec);
        for (int l = 0; l < L && r0 + l < n_runs; ++l) {
            double *o = out + (r0 + l) * out_width;
            o[0] = bk.ev[l]; o[1] = bk.step[l]; o[2] = bk.amount[l]; o[3] = bk.rows[l];
            o[4] = bk.sum1[l]; o[5] = bk.sum2[l];
            for (int k = 0; k < N_ACC; ++k) o[6 + k] = bk.acc[k * L + l];
            for (int k = 0; k < n_state; ++k) o[OUT_HEAD + k] = y[k * L + l];
        }
    }
    FILE *f = fopen(argv[2], "wb");
    if (!f || fwrite(out, sizeof(double), out_width * n_runs, f) != (size_t)(out_width * n_runs)) {
        fprintf(stderr, "%s: cannot write\n", argv[2]);
        return 2;
    }
    fclose(f);
    printf("lanes: %d\nruns: %ld\nwall_s: %.6f\ncpu_s: %.6f\n", L, n_runs, wall, cpu);
    return 0;
}
