/* Global planning core: inflation, 8-connected A*, nearest free cell, lookahead (see astar.h). */
#include "astar.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define SQRT2 1.4142135623730951

void adp_inflate(const uint8_t *grid, int rows, int cols, double radius, adp_inflate_shape shape,
                 uint8_t *out) {
    size_t n = (size_t)rows * (size_t)cols;
    for (size_t i = 0; i < n; i++) out[i] = grid[i] != 0;
    if (!(radius >= 1.0)) return; /* below one cell (or NaN) no neighbour is within reach */
    /* beyond the grid's extent a larger radius changes nothing (and must not overflow int) */
    int r = radius > (double)(rows + cols) ? rows + cols : (int)floor(radius);
    double r2 = radius * radius;
    for (int i = 0; i < rows; i++) {
        for (int j = 0; j < cols; j++) {
            if (!grid[(size_t)i * cols + j]) continue;
            int i0 = i - r < 0 ? 0 : i - r, i1 = i + r >= rows ? rows - 1 : i + r;
            int j0 = j - r < 0 ? 0 : j - r, j1 = j + r >= cols ? cols - 1 : j + r;
            for (int a = i0; a <= i1; a++) {
                uint8_t *row = out + (size_t)a * cols;
                int di = a - i;
                for (int b = j0; b <= j1; b++) {
                    int dj = b - j;
                    if (shape == ADP_INFLATE_SQUARE || (double)(di * di + dj * dj) <= r2) row[b] = 1;
                }
            }
        }
    }
}

typedef struct {
    double f, h;
    uint32_t seq;
    int32_t node;
} heap_item;

static int item_less(const heap_item *a, const heap_item *b) {
    if (a->f != b->f) return a->f < b->f;
    if (a->h != b->h) return a->h < b->h;
    return a->seq < b->seq;
}

typedef struct {
    heap_item *items;
    size_t len, cap;
} heap;

static int heap_push(heap *hp, heap_item it) {
    if (hp->len == hp->cap) {
        size_t cap = hp->cap ? 2 * hp->cap : 256;
        heap_item *p = realloc(hp->items, cap * sizeof *p);
        if (p == NULL) return -1;
        hp->items = p;
        hp->cap = cap;
    }
    size_t k = hp->len++;
    while (k > 0) {
        size_t parent = (k - 1) / 2;
        if (!item_less(&it, &hp->items[parent])) break;
        hp->items[k] = hp->items[parent];
        k = parent;
    }
    hp->items[k] = it;
    return 0;
}

static heap_item heap_pop(heap *hp) {
    heap_item top = hp->items[0];
    heap_item last = hp->items[--hp->len];
    size_t k = 0, n = hp->len;
    for (;;) {
        size_t c = 2 * k + 1;
        if (c >= n) break;
        if (c + 1 < n && item_less(&hp->items[c + 1], &hp->items[c])) c++;
        if (!item_less(&hp->items[c], &last)) break;
        hp->items[k] = hp->items[c];
        k = c;
    }
    if (n > 0) hp->items[k] = last;
    return top;
}

static double octile(int r, int c, int gr, int gc) {
    int dr = abs(r - gr), dc = abs(c - gc);
    int lo = dr < dc ? dr : dc, hi = dr < dc ? dc : dr;
    return (double)(hi - lo) + SQRT2 * (double)lo;
}

int adp_astar(const uint8_t *blocked, int rows, int cols, int sr, int sc, int gr, int gc,
              int corner_cut, int64_t *path_out, double *cost_out) {
    if (rows <= 0 || cols <= 0) return -1;
    if (sr < 0 || sr >= rows || sc < 0 || sc >= cols || gr < 0 || gr >= rows || gc < 0 ||
        gc >= cols)
        return -1;
    size_t n = (size_t)rows * (size_t)cols;
    int32_t start = sr * cols + sc, goal = gr * cols + gc;
    if (blocked[start] || blocked[goal]) return -1;

    double *g = malloc(n * sizeof *g);
    int32_t *parent = malloc(n * sizeof *parent);
    uint8_t *closed = calloc(n, 1);
    heap hp = {NULL, 0, 0};
    int result = -2;
    if (g == NULL || parent == NULL || closed == NULL) goto done;
    for (size_t i = 0; i < n; i++) g[i] = INFINITY;

    static const int DR[8] = {-1, 0, 1, 0, -1, -1, 1, 1};
    static const int DC[8] = {0, 1, 0, -1, -1, 1, 1, -1};
    uint32_t seq = 0;
    g[start] = 0.0;
    parent[start] = -1;
    double h0 = octile(sr, sc, gr, gc);
    if (heap_push(&hp, (heap_item){h0, h0, seq++, start}) < 0) goto done;
    result = 0;
    while (hp.len > 0) {
        heap_item it = heap_pop(&hp);
        int32_t u = it.node;
        if (closed[u]) continue;
        closed[u] = 1;
        if (u == goal) {
            int len = 0;
            for (int32_t v = goal; v >= 0; v = parent[v]) len++;
            int k = len;
            for (int32_t v = goal; v >= 0; v = parent[v]) {
                k--;
                path_out[2 * k] = v / cols;
                path_out[2 * k + 1] = v % cols;
            }
            *cost_out = g[goal];
            result = len;
            break;
        }
        int ur = u / cols, uc = u % cols;
        for (int d = 0; d < 8; d++) {
            int vr = ur + DR[d], vc = uc + DC[d];
            if (vr < 0 || vr >= rows || vc < 0 || vc >= cols) continue;
            int32_t v = vr * cols + vc;
            if (blocked[v] || closed[v]) continue;
            int diag = d >= 4;
            if (diag && !corner_cut &&
                (blocked[(size_t)vr * cols + uc] || blocked[(size_t)ur * cols + vc]))
                continue;
            double gv = g[u] + (diag ? SQRT2 : 1.0);
            if (gv < g[v]) {
                g[v] = gv;
                parent[v] = u;
                double h = octile(vr, vc, gr, gc);
                if (heap_push(&hp, (heap_item){gv + h, h, seq++, v}) < 0) {
                    result = -2;
                    goto done;
                }
            }
        }
    }
done:
    free(g);
    free(parent);
    free(closed);
    free(hp.items);
    return result;
}

int adp_nearest_free(const uint8_t *blocked, int rows, int cols, int r, int c, int *out_r,
                     int *out_c) {
    long best = -1;
    int br = 0, bc = 0;
    /* Grow square rings around (r, c); a ring at Chebyshev distance k holds no cell nearer
     * than k, so once k^2 exceeds the best squared distance nothing closer remains. */
    int kmax = rows + cols + abs(r) + abs(c);
    for (int k = 0; k <= kmax; k++) {
        if (best >= 0 && (long)k * k > best) break;
        for (int i = r - k; i <= r + k; i++) {
            if (i < 0 || i >= rows) continue;
            int on_edge_row = (i == r - k || i == r + k);
            int step = on_edge_row ? 1 : 2 * k;
            for (int j = c - k; j <= c + k; j += step > 0 ? step : 1) {
                if (j < 0 || j >= cols || blocked[(size_t)i * cols + j]) continue;
                long d2 = (long)(i - r) * (i - r) + (long)(j - c) * (j - c);
                if (best < 0 || d2 < best || (d2 == best && (i < br || (i == br && j < bc)))) {
                    best = d2;
                    br = i;
                    bc = j;
                }
            }
        }
    }
    if (best < 0) return 0;
    *out_r = br;
    *out_c = bc;
    return 1;
}

void adp_path_project(const double *pts, int n, double px, double py, adp_path_pos *pos) {
    /* The nearest point over all segments, the earliest on ties. */
    int best_seg = 0;
    double best_t = 0.0, best_d2 = INFINITY, s_before = 0.0, s_best = 0.0;
    for (int k = 0; k + 1 < n; k++) {
        double ax = pts[2 * k], ay = pts[2 * k + 1];
        double dx = pts[2 * k + 2] - ax, dy = pts[2 * k + 3] - ay;
        double len2 = dx * dx + dy * dy;
        double t = len2 > 0.0 ? ((px - ax) * dx + (py - ay) * dy) / len2 : 0.0;
        t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
        double ex = ax + t * dx - px, ey = ay + t * dy - py;
        double d2 = ex * ex + ey * ey;
        if (d2 < best_d2) {
            best_d2 = d2;
            best_seg = k;
            best_t = t;
            s_best = s_before;
        }
        s_before += sqrt(len2);
    }
    pos->seg = best_seg;
    pos->t = best_t;
    pos->s = s_best;
}

double adp_path_walk(const double *pts, int n, const adp_path_pos *pos, double dist,
                     double *out) {
    if (n == 1) {
        out[0] = pts[0];
        out[1] = pts[1];
        return 0.0;
    }
    double remaining = dist > 0.0 ? dist : 0.0;
    double s = pos->s;
    for (int k = pos->seg; k + 1 < n; k++) {
        double ax = pts[2 * k], ay = pts[2 * k + 1];
        double dx = pts[2 * k + 2] - ax, dy = pts[2 * k + 3] - ay;
        double len = sqrt(dx * dx + dy * dy);
        double t0 = k == pos->seg ? pos->t : 0.0;
        double avail = (1.0 - t0) * len;
        if (remaining <= avail && len > 0.0) {
            double t = t0 + remaining / len;
            out[0] = ax + t * dx;
            out[1] = ay + t * dy;
            return s + t * len;
        }
        remaining -= avail;
        s += len;
    }
    out[0] = pts[2 * (n - 1)];
    out[1] = pts[2 * (n - 1) + 1];
    return s;
}

double adp_path_lookahead(const double *pts, int n, double px, double py, double dist,
                          double *out) {
    adp_path_pos pos = {0, 0.0, 0.0};
    if (n > 1) adp_path_project(pts, n, px, py, &pos);
    return adp_path_walk(pts, n, &pos, dist, out);
}
