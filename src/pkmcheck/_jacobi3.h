/* The singular values of a 3x3 matrix by one-sided Jacobi rotations (Hestenes), one
 * definition for the compiled passes that need them (mechanisms/_orthoglide.c, the
 * Orthoglide's lambda; validate/_spatial.c, its fast pass). */
#ifndef PKMCHECK_JACOBI3_H
#define PKMCHECK_JACOBI3_H

#include <math.h>

/* The singular values of m (row major) in sv, descending: the columns are rotated
 * pairwise until each pair is orthogonal to 1e-15 relative; their norms, the singular
 * values, are then within a few units of 2^-53 of the Frobenius norm (Demmel and
 * Veselic, "Jacobi's method is more accurate than QR", SIAM J. Matrix Anal. Appl. 13(4),
 * 1992), as LAPACK's SVD is. At most 40 sweeps; a 3x3 needs five or six. */
static void singular_values_3x3(const double m[9], double sv[3])
{
    double a[3][3]; /* a[column][row] */
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            a[c][r] = m[3 * r + c];
    for (int sweep = 0; sweep < 40; sweep++) {
        int rotated = 0;
        for (int p = 0; p < 2; p++)
            for (int q = p + 1; q < 3; q++) {
                double al = 0.0, be = 0.0, ga = 0.0;
                for (int r = 0; r < 3; r++) {
                    al += a[p][r] * a[p][r];
                    be += a[q][r] * a[q][r];
                    ga += a[p][r] * a[q][r];
                }
                if (ga == 0.0 || fabs(ga) <= 1e-15 * sqrt(al * be))
                    continue;
                rotated = 1;
                double zeta = (be - al) / (2.0 * ga);
                double t = (zeta >= 0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
                double c = 1.0 / sqrt(1.0 + t * t), s = c * t;
                for (int r = 0; r < 3; r++) {
                    double x = a[p][r], y = a[q][r];
                    a[p][r] = c * x - s * y;
                    a[q][r] = s * x + c * y;
                }
            }
        if (!rotated)
            break;
    }
    double n[3];
    for (int c = 0; c < 3; c++)
        n[c] = sqrt(a[c][0] * a[c][0] + a[c][1] * a[c][1] + a[c][2] * a[c][2]);
    /* sorted descending, three compares */
    double t;
    if (n[0] < n[1]) { t = n[0]; n[0] = n[1]; n[1] = t; }
    if (n[1] < n[2]) { t = n[1]; n[1] = n[2]; n[2] = t; }
    if (n[0] < n[1]) { t = n[0]; n[0] = n[1]; n[1] = t; }
    sv[0] = n[0];
    sv[1] = n[1];
    sv[2] = n[2];
}

#endif
