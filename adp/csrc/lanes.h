/* Four doubles at a time: GCC vector extensions compiled for AVX2, for loops whose results
 * must equal the scalar code's bit for bit.  Elementwise +, -, *, / and comparisons round and
 * compare exactly as scalar doubles do, and no product is fused into a sum (AVX2 alone does
 * not enable FMA, and the build passes -ffp-contract=off); selects replace the scalar code's
 * ternaries.  Available on x86-64 (ADP_LANES); a function using it is marked
 * ADP_LANES_TARGET and called only when adp_lanes_available() -- emulated in pairs of SSE2
 * registers the vectors were slower than the scalar loops (measured), so CPUs without AVX2
 * run those. */
#ifndef ADP_LANES_H
#define ADP_LANES_H

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define ADP_LANES 1
#define ADP_LANES_TARGET __attribute__((target("avx2")))

typedef double v4d __attribute__((vector_size(32)));
typedef __typeof__((v4d){0} < (v4d){0}) v4m; /* lane masks: all ones or zero */
#define V4(a) ((v4d){(a), (a), (a), (a)})
/* m ? a : b per lane */
#define SEL(m, a, b) ((v4d)(((v4m)(a) & (m)) | ((v4m)(b) & ~(m))))
/* adp_clamp per lane: x < lo ? lo : (x > hi ? hi : x) */
#define CLAMP4(x, lo, hi) SEL((x) < (lo), (lo), SEL((x) > (hi), (hi), (x)))
#define ALL4(m) (((m)[0] & (m)[1] & (m)[2] & (m)[3]) != 0)

/* 1 if this CPU runs ADP_LANES_TARGET code (it reads the CPU model libgcc filled in at load
 * time). */
static inline int adp_lanes_available(void) { return __builtin_cpu_supports("avx2"); }
#else
static inline int adp_lanes_available(void) { return 0; }
#endif

#endif
