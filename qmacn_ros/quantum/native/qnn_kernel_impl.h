/* One precision of the kernel (included by qnn_kernel.c with REAL and NAME defined).
 *
 * Layouts (all C-contiguous, complex numbers as (re, im) pairs, 2x2 matrices row-major):
 *   cs, sn  (R, n, C, q)      cos and sin of half the encoding angle a / 2
 *   U       (R, K, q, 2, 2, 2) the U3 of qubit j in block k
 *   W       (R, K, P, 2, 2, 2) the target matrix of ring gate p in block k
 *   out     (R, n, 2^q, 2)    the final state
 *   saved   (R, tiles, K, 2, 2^q, LANES) the state entering each block (for the backward), opaque
 *   gout    (R, n, 2^q, 2)    dL/dRe out + i dL/dIm out (torch's convention for complex gradients)
 * The backward adds dL/dU, dL/dW (same convention) and dL/dcs, dL/dsn (real) into zeroed arrays;
 * with gcs = gsn = NULL it skips the input gradient.
 */

/* The encoding rotation E(a) = RX / RY / RZ(a) from c = cos(a/2), s = sin(a/2): e[8] = 2x2 (re, im). */
static void NAME(encoding)(int enc, REAL c, REAL s, REAL *e) {
    if (enc == 0) {        /* RX = [[c, -i s], [-i s, c]] */
        e[0] = c; e[1] = 0; e[2] = 0; e[3] = -s; e[4] = 0; e[5] = -s; e[6] = c; e[7] = 0;
    } else if (enc == 1) { /* RY = [[c, -s], [s, c]] */
        e[0] = c; e[1] = 0; e[2] = -s; e[3] = 0; e[4] = s; e[5] = 0; e[6] = c; e[7] = 0;
    } else {               /* RZ = diag(c - i s, c + i s) */
        e[0] = c; e[1] = -s; e[2] = 0; e[3] = 0; e[4] = 0; e[5] = 0; e[6] = c; e[7] = s;
    }
}

/* psi <- G psi on the basis pairs, G per lane: g[(2e) * LANES + t] = Re G_e, g[(2e+1) * LANES + t] = Im. */
static void NAME(gate)(REAL *restrict sr, REAL *restrict si, const int *restrict pairs, int np,
                       const REAL *restrict g) {
    const REAL *g0r = g, *g0i = g + LANES, *g1r = g + 2 * LANES, *g1i = g + 3 * LANES;
    const REAL *g2r = g + 4 * LANES, *g2i = g + 5 * LANES, *g3r = g + 6 * LANES, *g3i = g + 7 * LANES;
    for (int m = 0; m < np; m++) {
        REAL *ar = sr + pairs[2 * m] * LANES, *ai = si + pairs[2 * m] * LANES;
        REAL *br = sr + pairs[2 * m + 1] * LANES, *bi = si + pairs[2 * m + 1] * LANES;
#pragma GCC ivdep
        for (int t = 0; t < LANES; t++) {
            REAL xr = ar[t], xi = ai[t], yr = br[t], yi = bi[t];
            ar[t] = g0r[t] * xr - g0i[t] * xi + g1r[t] * yr - g1i[t] * yi;
            ai[t] = g0r[t] * xi + g0i[t] * xr + g1r[t] * yi + g1i[t] * yr;
            br[t] = g2r[t] * xr - g2i[t] * xi + g3r[t] * yr - g3i[t] * yi;
            bi[t] = g2r[t] * xi + g2i[t] * xr + g3r[t] * yi + g3i[t] * yr;
        }
    }
}

/* Backward of NAME(gate): x = the state before the gate, h = dL/dpsi after it (becomes dL/dpsi before:
 * h <- G^dagger h); acc (8 x LANES) += per-lane dL/dG_ab = sum over pairs h_a conj(x_b). */
static void NAME(gate_back)(REAL *restrict hr, REAL *restrict hi, const REAL *restrict xr,
                            const REAL *restrict xi, const int *restrict pairs, int np,
                            const REAL *restrict g, REAL *restrict acc) {
    const REAL *g0r = g, *g0i = g + LANES, *g1r = g + 2 * LANES, *g1i = g + 3 * LANES;
    const REAL *g2r = g + 4 * LANES, *g2i = g + 5 * LANES, *g3r = g + 6 * LANES, *g3i = g + 7 * LANES;
    REAL *a0r = acc, *a0i = acc + LANES, *a1r = acc + 2 * LANES, *a1i = acc + 3 * LANES;
    REAL *a2r = acc + 4 * LANES, *a2i = acc + 5 * LANES, *a3r = acc + 6 * LANES, *a3i = acc + 7 * LANES;
    for (int m = 0; m < np; m++) {
        int ia = pairs[2 * m] * LANES, ib = pairs[2 * m + 1] * LANES;
#pragma GCC ivdep
        for (int t = 0; t < LANES; t++) {
            REAL har = hr[ia + t], hai = hi[ia + t], hbr = hr[ib + t], hbi = hi[ib + t];
            REAL xar = xr[ia + t], xai = xi[ia + t], xbr = xr[ib + t], xbi = xi[ib + t];
            a0r[t] += har * xar + hai * xai;  a0i[t] += hai * xar - har * xai;  /* h_a conj(x_a) */
            a1r[t] += har * xbr + hai * xbi;  a1i[t] += hai * xbr - har * xbi;  /* h_a conj(x_b) */
            a2r[t] += hbr * xar + hbi * xai;  a2i[t] += hbi * xar - hbr * xai;  /* h_b conj(x_a) */
            a3r[t] += hbr * xbr + hbi * xbi;  a3i[t] += hbi * xbr - hbr * xbi;  /* h_b conj(x_b) */
            /* G^dagger h: new h_a = conj(G00) h_a + conj(G10) h_b, new h_b = conj(G01) h_a + conj(G11) h_b */
            hr[ia + t] = g0r[t] * har + g0i[t] * hai + g2r[t] * hbr + g2i[t] * hbi;
            hi[ia + t] = g0r[t] * hai - g0i[t] * har + g2r[t] * hbi - g2i[t] * hbr;
            hr[ib + t] = g1r[t] * har + g1i[t] * hai + g3r[t] * hbr + g3i[t] * hbi;
            hi[ib + t] = g1r[t] * hai - g1i[t] * har + g3r[t] * hbi - g3i[t] * hbr;
        }
    }
}

/* Lane layout of a 2x2 matrix m[8] that every lane shares. */
static void NAME(broadcast)(const REAL *m, REAL *g) {
    for (int e = 0; e < 8; e++)
        for (int t = 0; t < LANES; t++) g[e * LANES + t] = m[e];
}

/* Per-lane encoding rotations E(a) (8 x LANES, the layout of NAME(gate)) of the tile's samples for one
 * qubit and chunk; pad lanes repeat the last sample. */
static void NAME(encoding_lanes)(int enc, const REAL *cs, const REAL *sn, int stride, int offset, int nv, REAL *e) {
    REAL c[LANES], s[LANES];
    for (int t = 0; t < LANES; t++) {
        int x = t < nv ? t : nv - 1;
        c[t] = cs[x * stride + offset];
        s[t] = sn[x * stride + offset];
    }
    for (int t = 0; t < LANES; t++) {
        REAL v[8];
        NAME(encoding)(enc, c[t], s[t], v);
        for (int x = 0; x < 8; x++) e[x * LANES + t] = v[x];
    }
}

/* Per-lane 2x2 products out = a @ b, with a shared (a[8]) or per lane, b per lane; conj_a: a^dagger @ b;
 * conj_b: a @ b^dagger. Lane arrays are 8 x LANES. */
static void NAME(mat2_lanes)(const REAL *a, int a_shared, int conj_a, const REAL *b, int conj_b, REAL *out) {
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) {
            REAL *outr = out + (2 * (i * 2 + j)) * LANES, *outi = outr + LANES;
            for (int t = 0; t < LANES; t++) { outr[t] = 0; outi[t] = 0; }
            for (int m = 0; m < 2; m++) {
                int ia = conj_a ? (m * 2 + i) : (i * 2 + m);
                int ib = conj_b ? (j * 2 + m) : (m * 2 + j);
                REAL sa = conj_a ? -1 : 1, sb = conj_b ? -1 : 1;
                const REAL *br = b + (2 * ib) * LANES, *bi = br + LANES;
                if (a_shared) {
                    REAL ar = a[2 * ia], ai = sa * a[2 * ia + 1];
                    for (int t = 0; t < LANES; t++) {
                        outr[t] += ar * br[t] - ai * sb * bi[t];
                        outi[t] += ar * sb * bi[t] + ai * br[t];
                    }
                } else {
                    const REAL *ar = a + (2 * ia) * LANES, *ai = ar + LANES;
                    for (int t = 0; t < LANES; t++) {
                        outr[t] += ar[t] * br[t] - sa * ai[t] * sb * bi[t];
                        outi[t] += ar[t] * sb * bi[t] + sa * ai[t] * br[t];
                    }
                }
            }
        }
}

static void NAME(initial_state)(int dim, int init, REAL *st) {
    memset(st, 0, sizeof(REAL) * 2 * dim * LANES);
    REAL amp = init ? (REAL)1 / sqrt((REAL)dim) : (REAL)1;
    for (int i = 0; i < (init ? dim : 1); i++)
        for (int t = 0; t < LANES; t++) st[i * LANES + t] = amp;
}

/* Pair lists: qubit j at pairs + j * dim (dim / 2 pairs), ring gate p at pairs + (q + p) * dim. */
static int *NAME(pair_lists)(int q, int P, const int *ring, int *counts) {
    int dim = 1 << q;
    int *pairs = malloc(sizeof(int) * (size_t)(q + P) * dim);
    if (!pairs) return NULL;
    for (int j = 0; j < q; j++) counts[j] = qnn_pairs(q, j, -1, pairs + j * dim);
    for (int p = 0; p < P; p++) counts[q + p] = qnn_pairs(q, ring[2 * p + 1], ring[2 * p], pairs + (q + p) * dim);
    return pairs;
}

int NAME(qnn_forward)(int q, int K, int C, int P, const int *ring, int enc, int init, int R, int n,
                      const REAL *cs, const REAL *sn, const REAL *U, const REAL *W, REAL *out, REAL *saved) {
    if (!qnn_valid_shape(q, K, C, P, ring, R, n)) return -1;
    int dim = 1 << q, tiles = (n + LANES - 1) / LANES, stride = C * q;
    size_t slot = (size_t)2 * dim * LANES;
    int counts[3 * MAX_QUBITS];  /* q + P <= 3 MAX_QUBITS (qnn_valid_shape) */
    int *pairs = NAME(pair_lists)(q, P, ring, counts);
    REAL *st = malloc(sizeof(REAL) * slot), *g = malloc(sizeof(REAL) * 8 * LANES), e[8 * LANES];
    if (!pairs || !st || !g) { free(pairs); free(st); free(g); return -2; }
    for (int r = 0; r < R; r++) {
        for (int tile = 0; tile < tiles; tile++) {
            int s0 = tile * LANES, nv = n - s0 < LANES ? n - s0 : LANES;
            const REAL *tcs = cs + ((size_t)r * n + s0) * stride, *tsn = sn + ((size_t)r * n + s0) * stride;
            NAME(initial_state)(dim, init, st);
            for (int k = 0; k < K; k++) {
                if (saved) memcpy(saved + (((size_t)r * tiles + tile) * K + k) * slot, st, sizeof(REAL) * slot);
                int chunk = k % C;
                for (int j = 0; j < q; j++) {
                    NAME(encoding_lanes)(enc, tcs, tsn, stride, chunk * q + j, nv, e);
                    NAME(mat2_lanes)(U + (((size_t)r * K + k) * q + j) * 8, 1, 0, e, 0, g);  /* G = U E */
                    NAME(gate)(st, st + dim * LANES, pairs + j * dim, counts[j], g);
                }
                for (int p = 0; p < P; p++) {
                    NAME(broadcast)(W + (((size_t)r * K + k) * P + p) * 8, g);
                    NAME(gate)(st, st + dim * LANES, pairs + (q + p) * dim, counts[q + p], g);
                }
            }
            REAL *o = out + ((size_t)r * n + s0) * dim * 2;
            for (int t = 0; t < nv; t++)
                for (int i = 0; i < dim; i++) {
                    o[(t * dim + i) * 2] = st[i * LANES + t];
                    o[(t * dim + i) * 2 + 1] = st[(dim + i) * LANES + t];
                }
        }
    }
    free(pairs); free(st); free(g);
    return 0;
}

int NAME(qnn_backward)(int q, int K, int C, int P, const int *ring, int enc, int init, int R, int n,
                       const REAL *cs, const REAL *sn, const REAL *U, const REAL *W, const REAL *saved,
                       const REAL *gout, REAL *gU, REAL *gW, REAL *gcs, REAL *gsn) {
    (void)init;
    if (!qnn_valid_shape(q, K, C, P, ring, R, n)) return -1;
    int dim = 1 << q, tiles = (n + LANES - 1) / LANES, stride = C * q, half = dim * LANES;
    size_t slot = (size_t)2 * dim * LANES;
    int counts[3 * MAX_QUBITS];  /* q + P <= 3 MAX_QUBITS (qnn_valid_shape) */
    int *pairs = NAME(pair_lists)(q, P, ring, counts);
    REAL *st = malloc(sizeof(REAL) * slot * (q + P + 1));  /* the state before every gate of a block, and after */
    REAL *h = malloc(sizeof(REAL) * slot);
    REAL *gq = malloc(sizeof(REAL) * 8 * LANES * q);       /* the block's per-lane qubit gates G_j */
    REAL *eq = malloc(sizeof(REAL) * 8 * LANES * q);       /* and their encodings E_j */
    REAL *g = malloc(sizeof(REAL) * 8 * LANES), *acc = malloc(sizeof(REAL) * 8 * LANES);
    if (!pairs || !st || !h || !gq || !eq || !g || !acc) {
        free(pairs); free(st); free(h); free(gq); free(eq); free(g); free(acc);
        return -2;
    }
    for (int r = 0; r < R; r++) {
        for (int tile = 0; tile < tiles; tile++) {
            int s0 = tile * LANES, nv = n - s0 < LANES ? n - s0 : LANES;
            const REAL *tcs = cs + ((size_t)r * n + s0) * stride, *tsn = sn + ((size_t)r * n + s0) * stride;
            size_t row = ((size_t)r * n + s0) * stride;  /* gcs, gsn may be NULL: no input gradient */
            REAL *tgcs = gcs ? gcs + row : NULL, *tgsn = gsn ? gsn + row : NULL;
            const REAL *go = gout + ((size_t)r * n + s0) * dim * 2;
            memset(h, 0, sizeof(REAL) * slot);  /* pad lanes keep h = 0: they add nothing */
            for (int t = 0; t < nv; t++)
                for (int i = 0; i < dim; i++) {
                    h[i * LANES + t] = go[(t * dim + i) * 2];
                    h[half + i * LANES + t] = go[(t * dim + i) * 2 + 1];
                }
            for (int k = K - 1; k >= 0; k--) {
                int chunk = k % C;
                const REAL *uk = U + ((size_t)r * K + k) * q * 8;
                const REAL *wk = W + ((size_t)r * K + k) * P * 8;
                memcpy(st, saved + (((size_t)r * tiles + tile) * K + k) * slot, sizeof(REAL) * slot);
                for (int j = 0; j < q; j++) {  /* recompute the block, keeping every intermediate state */
                    REAL *gj = gq + j * 8 * LANES, *next = st + (j + 1) * slot;
                    NAME(encoding_lanes)(enc, tcs, tsn, stride, chunk * q + j, nv, eq + j * 8 * LANES);
                    NAME(mat2_lanes)(uk + j * 8, 1, 0, eq + j * 8 * LANES, 0, gj);
                    memcpy(next, st + j * slot, sizeof(REAL) * slot);
                    NAME(gate)(next, next + half, pairs + j * dim, counts[j], gj);
                }
                for (int p = 0; p < P; p++) {
                    REAL *next = st + (q + p + 1) * slot;
                    NAME(broadcast)(wk + p * 8, g);
                    memcpy(next, st + (q + p) * slot, sizeof(REAL) * slot);
                    NAME(gate)(next, next + half, pairs + (q + p) * dim, counts[q + p], g);
                }
                for (int p = P - 1; p >= 0; p--) {
                    const REAL *x = st + (q + p) * slot;
                    NAME(broadcast)(wk + p * 8, g);
                    memset(acc, 0, sizeof(REAL) * 8 * LANES);
                    NAME(gate_back)(h, h + half, x, x + half, pairs + (q + p) * dim, counts[q + p], g, acc);
                    REAL *gw = gW + (((size_t)r * K + k) * P + p) * 8;
                    for (int e = 0; e < 8; e++) {
                        REAL sum = 0;
                        for (int t = 0; t < LANES; t++) sum += acc[e * LANES + t];
                        gw[e] += sum;
                    }
                }
                for (int j = q - 1; j >= 0; j--) {
                    const REAL *x = st + j * slot;
                    memset(acc, 0, sizeof(REAL) * 8 * LANES);
                    NAME(gate_back)(h, h + half, x, x + half, pairs + j * dim, counts[j], gq + j * 8 * LANES, acc);
                    REAL *gu = gU + (((size_t)r * K + k) * q + j) * 8;
                    int offset = chunk * q + j;
                    /* G = U E: dL/dU = sum over lanes of dL/dG E^dagger; dL/dE = U^dagger dL/dG */
                    REAL du[8 * LANES], de[8 * LANES];
                    const REAL *ej = eq + j * 8 * LANES;
                    NAME(mat2_lanes)(acc, 0, 0, ej, 1, du);
                    for (int x8 = 0; x8 < 8; x8++) {  /* pad lanes hold dL/dG = 0 */
                        REAL sum = 0;
                        for (int t = 0; t < LANES; t++) sum += du[x8 * LANES + t];
                        gu[x8] += sum;
                    }
                    if (!tgcs) continue;
                    NAME(mat2_lanes)(uk + j * 8, 1, 1, acc, 0, de);
                    /* dL/dc = Re sum conj(dL/dE) dE/dc, likewise s (E's entries are linear in c, s) */
                    const REAL *d0r = de, *d0i = de + LANES, *d1r = de + 2 * LANES, *d1i = de + 3 * LANES;
                    const REAL *d2r = de + 4 * LANES, *d2i = de + 5 * LANES, *d3r = de + 6 * LANES, *d3i = de + 7 * LANES;
                    for (int t = 0; t < nv; t++) {
                        REAL ds = enc == 0 ? -d1i[t] - d2i[t] : enc == 1 ? -d1r[t] + d2r[t] : -d0i[t] + d3i[t];
                        tgcs[t * stride + offset] += d0r[t] + d3r[t];
                        tgsn[t * stride + offset] += ds;
                    }
                }
            }
        }
    }
    free(pairs); free(st); free(h); free(gq); free(eq); free(g); free(acc);
    return 0;
}
