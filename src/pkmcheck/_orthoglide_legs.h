/* The Orthoglide's legs over a box of tool points, in interval arithmetic: one
 * definition for the compiled passes that need them (mechanisms/_orthoglide.c, the
 * mechanism's box enclosures; validate/_spatial.c, the fast pass). The expressions are
 * OrthoglideMechanism._leg_boxes and _inverse_jacobian_box's, operation by operation
 * (the tests hold the two to the same bits). */
#ifndef PKMCHECK_ORTHOGLIDE_LEGS_H
#define PKMCHECK_ORTHOGLIDE_LEGS_H

#include <math.h>

static inline double max2(double a, double b) { return a > b ? a : b; }
static inline double min2(double a, double b) { return a < b ? a : b; }

/* the range [slo, shi] of x^2 for x in [lo, hi] */
static void square(double lo, double hi, double *slo, double *shi)
{
    double a = lo * lo, b = hi * hi;
    *slo = (lo <= 0.0 && hi >= 0.0) ? 0.0 : min2(a, b);
    *shi = max2(a, b);
}

/* Over the box [blo, bhi] (base-frame mm) for the legs (legs: per leg i at 8 i its rail's
 * origin O (3), direction u (3), length L and working mode sigma): t_i = u_i.(P - O_i)'s
 * exact range (tlo, thi), n_i's components' (nlo, nhi: n_i = (I - u_i u_i^T)(P - O_i)),
 * the upper bound n2hi of |n_i|^2, r_i = sqrt(L_i^2 - |n_i|^2)'s range (rlo, rhi, clipped
 * to the reach) and J^-1's entries u_ij + sigma_i n_ij / r_i by interval division (m_lo,
 * m_hi, row major; -inf/+inf in the row of a leg whose rlo is not > 0, and *finite_out
 * false). */
static void orthoglide_legs(const double *legs, const double *blo, const double *bhi,
                            double tlo[3], double thi[3], double nlo[3][3],
                            double nhi[3][3], double n2hi[3], double rlo[3], double rhi[3],
                            double m_lo[9], double m_hi[9], int *finite_out)
{
    double mid[3], half[3];
    for (int j = 0; j < 3; j++) {
        mid[j] = 0.5 * (blo[j] + bhi[j]);
        half[j] = 0.5 * (bhi[j] - blo[j]);
    }
    int finite = 1;
    for (int i = 0; i < 3; i++) {
        const double *o = legs + 8 * i, *u = o + 3;
        const double len = o[6], sig = o[7], ll = len * len;
        double wm[3], tc = 0.0, tr = 0.0, n2lo = 0.0, n2h = 0.0;
        for (int j = 0; j < 3; j++)
            wm[j] = mid[j] - o[j];
        for (int j = 0; j < 3; j++) {
            tc += wm[j] * u[j];
            tr += half[j] * fabs(u[j]);
        }
        for (int j = 0; j < 3; j++) {
            double nc = 0.0, nr = 0.0;
            for (int l = 0; l < 3; l++) {
                double pr = (j == l ? 1.0 : 0.0) - u[j] * u[l];
                nc += pr * wm[l];
                nr += fabs(pr) * half[l];
            }
            nlo[i][j] = nc - nr;
            nhi[i][j] = nc + nr;
            double slo, shi;
            square(nlo[i][j], nhi[i][j], &slo, &shi);
            n2lo += slo;
            n2h += shi;
        }
        tlo[i] = tc - tr;
        thi[i] = tc + tr;
        n2hi[i] = n2h;
        rlo[i] = sqrt(max2(0.0, ll - n2h));
        rhi[i] = sqrt(max2(0.0, ll - n2lo));
        for (int j = 0; j < 3; j++) {
            double qlo = -INFINITY, qhi = INFINITY;
            if (rlo[i] > 0.0) {
                double q1 = nlo[i][j] / rlo[i], q2 = nlo[i][j] / rhi[i];
                double q3 = nhi[i][j] / rlo[i], q4 = nhi[i][j] / rhi[i];
                qlo = min2(min2(q1, q2), min2(q3, q4));
                qhi = max2(max2(q1, q2), max2(q3, q4));
            } else {
                finite = 0;
            }
            m_lo[3 * i + j] = u[j] + (sig > 0 ? qlo : -qhi);
            m_hi[3 * i + j] = u[j] + (sig > 0 ? qhi : -qlo);
        }
    }
    *finite_out = finite;
}

#endif
