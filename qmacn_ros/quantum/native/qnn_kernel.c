/* Gate-by-gate statevector kernel of the QMACN ansatz, forward and adjoint backward (docs/quantum.md
 * "Native kernel"). Compiled at first use by qmacn_ros/quantum/native/build.py (gcc, ctypes), in float
 * (suffix _f32) and double (_f64) from qnn_kernel_impl.h.
 *
 * The circuit of qmacn_ros/quantum/circuit.py (Ansatz): start in |0...0> (init 0) or the uniform state
 * (init 1: the Hadamards before an RZ encoding); for block k = 0..K-1: on every qubit j the encoding
 * rotation E(a) of chunk c = k mod C, then U3 (merged into one 2x2 per sample, G = U3 E), then the ring
 * of controlled gates diag(I, W_p) on the (control, target) pairs p = 0..P-1 in order.
 *
 * Samples are processed LANES at a time (every amplitude is a vector over the lanes, so every gate is
 * elementwise across samples and vectorises whatever its qubit); the samples of a tile belong to one
 * run (one set of gate matrices). Qubit 0 is the most significant bit of a basis index.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define LANES 16
#define MAX_QUBITS 8

/* Basis-index pairs (i0, i1) that differ in bit `wire`, with bit `ctrl` = 1 when ctrl >= 0: out[2m], out[2m+1]. */
static int qnn_pairs(int q, int wire, int ctrl, int *out) {
    int dim = 1 << q, bit = 1 << (q - 1 - wire), count = 0;
    for (int i = 0; i < dim; i++) {
        if (i & bit) continue;
        if (ctrl >= 0 && !(i & (1 << (q - 1 - ctrl)))) continue;
        out[2 * count] = i;
        out[2 * count + 1] = i | bit;
        count++;
    }
    return count;
}

/* Whether the shape arguments are within what the buffers of this file are sized for. */
static int qnn_valid_shape(int q, int K, int C, int P, const int *ring, int R, int n) {
    if (q < 1 || q > MAX_QUBITS || K < 1 || C < 1 || P < 0 || P > 2 * MAX_QUBITS || R < 1 || n < 1) return 0;
    for (int p = 0; p < P; p++) {
        int c = ring[2 * p], t = ring[2 * p + 1];
        if (c < 0 || c >= q || t < 0 || t >= q || c == t) return 0;
    }
    return 1;
}

int qnn_lanes(void) { return LANES; }
int qnn_max_qubits(void) { return MAX_QUBITS; }

#define REAL float
#define NAME(x) x##_f32
#include "qnn_kernel_impl.h"
#undef REAL
#undef NAME

#define REAL double
#define NAME(x) x##_f64
#include "qnn_kernel_impl.h"
#undef REAL
#undef NAME
