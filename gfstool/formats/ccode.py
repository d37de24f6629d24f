"""C code export: one self-contained C99 file with ``void <name>_eval(const double *in, double *out)``.

No dynamic allocation (work arrays are automatic, sized at export time: the grid needs 3 x resolution
doubles of stack), only ``<math.h>`` (link with ``-lm``) and ``qsort`` from ``<stdlib.h>`` for the exact
centroid. The code mirrors ``gfstool.fis.evaluate`` operation by operation (same membership formulas,
same grid, same exact centroid, sequential reductions over rules/terms and numpy's pairwise summation
over grid points), so outputs equal gfstool's to a few ulps. ``in`` has n_inputs values in declaration
order, ``out`` receives n_outputs values. Export-only. Option ``name`` sets the C prefix (default: the
FIS name).
"""

from __future__ import annotations

import math
import re

from gfstool import __version__
from gfstool.errors import ExportError
from gfstool.formats.names import display
from gfstool.formats.pycode import fis_data
from gfstool.spec.fis import FisSpec

NAME = "c"
SUFFIXES = (".c",)
IMPORTABLE = False
DESCRIPTION = "self-contained C99 code, libm only (export only)"

_ENGINE = r"""
static double psum(const double *a, int n)
{
    /* numpy's pairwise summation, so that sums over grid points round as in gfstool */
    double res, r[8];
    int i, j, n2;
    if (n < 8) {
        res = 0.0;
        for (i = 0; i < n; i++) res += a[i];
        return res;
    }
    if (n <= 128) {
        for (j = 0; j < 8; j++) r[j] = a[j];
        for (i = 8; i < n - (n % 8); i += 8)
            for (j = 0; j < 8; j++) r[j] += a[i + j];
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++) res += a[i];
        return res;
    }
    n2 = n / 2;
    n2 -= n2 % 8;
    return psum(a, n2) + psum(a + n2, n - n2);
}

static double log1m(double v)
{
    /* log1p(-min(v, 1)); -inf at 1. Probabilistic OR is -expm1(sum log1m(m)), as gfstool computes it */
    return log1p(-(v < 1.0 ? v : 1.0));
}

static double trap(double x, double a, double b, double c, double d)
{
    double rise = (b > a) ? (x - a) / (b - a) : (x >= a ? 1.0 : 0.0);
    double fall = (d > c) ? (d - x) / (d - c) : (x <= d ? 1.0 : 0.0);
    double v = rise < fall ? rise : fall;
    return v < 0.0 ? 0.0 : (v > 1.0 ? 1.0 : v);
}

static double mu(int type, const double *p, double x)
{
    switch (type) {
    case 0: return trap(x, p[0], p[1], p[1], p[2]);
    case 1: return trap(x, p[0], p[1], p[2], p[3]);
    case 2: { double z = (x - p[1]) / p[0]; return exp(-0.5 * (z * z)); }
    case 3: return 1.0 / (1.0 + pow(fabs((x - p[2]) / p[0]), 2.0 * p[1]));
    default: return 1.0 / (1.0 + exp(-p[0] * (x - p[1])));
    }
}

#if !SUGENO && DEFUZZ == 5
static double centre(int type, const double *p)
{
    if (type == 1) return 0.5 * (p[1] + p[2]);
    if (type == 3) return p[2];
    return p[1];
}
#endif

#if !SUGENO && EXACT
static int cmp_double(const void *pa, const void *pb)
{
    double a = *(const double *)pa, b = *(const double *)pb;
    return (a > b) - (a < b);
}

/* exact centroid of g(y) = max_k imp(h_k, mu_k(y)) on [lo, hi] for tri/trap MFs (see gfstool.fis.evaluate) */
static int exact_centroid(int s0, int K, const double *h, double lo, double hi, double *result)
{
    double q[KMAX][4], m[2 * KMAX], k[2 * KMAX], cand[NCAND], areas[NCAND], moments[NCAND];
    double hs[KMAX] = {0.0}, top = 0.0, up;
    int j, e, e1, e2, n = 0, J;
    double area;
    for (j = 0; j < K; j++) top = h[j] > top ? h[j] : top;
    /* tiny activations: a power-of-two scale keeps the areas out of the subnormal numbers */
    up = top < ldexp(1.0, -900) ? ldexp(1.0, 900) : 1.0;
    for (j = 0; j < K; j++) hs[j] = IMP == 0 ? h[j] : h[j] * up;
    for (j = 0; j < K; j++) {
        const double *p = out_params[s0 + j];
        q[j][0] = p[0]; q[j][1] = p[1];
        if (out_type[s0 + j] == 0) { q[j][2] = p[1]; q[j][3] = p[2]; }
        else { q[j][2] = p[2]; q[j][3] = p[3]; }
    }
    for (j = 0; j < K; j++) {
        double s = IMP == 0 ? 1.0 : hs[j];
        m[j] = (q[j][1] > q[j][0]) ? s / (q[j][1] - q[j][0]) : NAN;
        k[j] = -m[j] * q[j][0];
        m[K + j] = (q[j][3] > q[j][2]) ? -s / (q[j][3] - q[j][2]) : NAN;
        k[K + j] = -m[K + j] * q[j][3];
    }
    for (j = 0; j < K; j++)
        for (e = 0; e < 4; e++) cand[n++] = q[j][e];
    for (e = 0; e < 2 * K; e++)
        for (j = 0; j < K; j++) cand[n++] = (hs[j] - k[e]) / m[e];
    for (e1 = 0; e1 < 2 * K; e1++)
        for (e2 = 0; e2 < 2 * K; e2++) cand[n++] = (k[e2] - k[e1]) / (m[e1] - m[e2]);
    cand[n++] = lo;
    cand[n++] = hi;
    for (j = 0; j < n; j++) {
        double v = cand[j];
        if (!isfinite(v)) v = lo;
        cand[j] = v < lo ? lo : (v > hi ? hi : v);
    }
    qsort(cand, (size_t)n, sizeof(double), cmp_double);
    J = n - 1;
    for (e = 0; e < J; e++) {
        double x0 = cand[e], L = cand[e + 1] - cand[e], g[2], xs[2], mid, slope, xm;
        int t;
        xs[0] = x0 + 0.25 * L;
        xs[1] = x0 + 0.75 * L;
        for (t = 0; t < 2; t++) {
            double best = 0.0;
            for (j = 0; j < K; j++) {
                double u = trap(xs[t], q[j][0], q[j][1], q[j][2], q[j][3]);
                double v = IMP == 0 ? (h[j] < u ? h[j] : u) * up : hs[j] * u;
                if (j == 0 || v > best) best = v;
            }
            g[t] = best;
        }
        mid = 0.5 * (g[0] + g[1]);
        slope = L > 0 ? (g[1] - g[0]) / (0.5 * L) : 0.0;
        xm = x0 + 0.5 * L;
        areas[e] = mid * L;
        moments[e] = L * (xm * mid + slope * L * L / 12.0);
    }
    area = psum(areas, J);
    if (!(area > 0)) return 0;
    *result = psum(moments, J) / area;
    return 1;
}
#endif

#if !SUGENO && !EXACT && DEFUZZ != 5
/* defuzzify g on the grid y (N points); returns 0 when g is empty */
static int defuzz_grid(const double *y, double *g, double *tmp, double *result)
{
    int i;
    double area = psum(g, RES);
    if (!(area > 0)) return 0;
#if DEFUZZ == 0
    for (i = 0; i < RES; i++) tmp[i] = g[i] * y[i];
    *result = psum(tmp, RES) / area;
#elif DEFUZZ == 1
    {
        double acc = 0.0, total;
        for (i = 0; i < RES; i++) { acc += g[i]; tmp[i] = acc; }
        total = tmp[RES - 1];
        for (i = 0; i < RES; i++) if (tmp[i] >= 0.5 * total) break;
        *result = y[i < RES ? i : RES - 1];
    }
#else
    {
        double gmax = g[0];
        int cnt = 0, first = -1, last = -1;
        for (i = 1; i < RES; i++) if (g[i] > gmax) gmax = g[i];
        for (i = 0; i < RES; i++) {
            int at = g[i] >= gmax * (1 - 1e-12);
            tmp[i] = at ? y[i] : 0.0;
            if (at) { cnt++; if (first < 0) first = i; last = i; }
        }
        (void)cnt;
        (void)first;
        (void)last;
#if DEFUZZ == 2
        *result = psum(tmp, RES) / (cnt > 1 ? cnt : 1);
#elif DEFUZZ == 3
        *result = y[first];
#else
        *result = y[last];
#endif
    }
#endif
    return 1;
}
#endif

void @NAME@_eval(const double *in, double *out)
{
    double x[NI], w[NR];
    int i, r, o;
    (void)in_range;
    (void)out_range;
    for (i = 0; i < NI; i++) {
        x[i] = in[i];
#if CLIP
        if (x[i] < in_range[i][0]) x[i] = in_range[i][0];
        if (x[i] > in_range[i][1]) x[i] = in_range[i][1];
#endif
    }
    for (r = 0; r < NR; r++) {
        double acc = conn[r] == 0 ? 1.0 : 0.0;
        for (i = 0; i < NI; i++) {
            double v;
            if (ante[r][i] < 0) continue;
            v = mu(in_type[in_start[i] + ante[r][i]], in_params[in_start[i] + ante[r][i]], x[i]);
            if (neg[r][i]) v = 1.0 - v;
            if (conn[r] == 0) {
                if (AND_OP == 0) acc = v < acc ? v : acc; else acc *= v;
            } else {
                if (OR_OP == 0) acc = v > acc ? v : acc; else acc += log1m(v);
            }
        }
        if (conn[r] == 1 && OR_OP == 1) acc = -expm1(acc);
        w[r] = acc * weight[r];
    }
    for (o = 0; o < NO; o++) {
        int s0 = out_start[o], K = out_start[o + 1] - out_start[o], ok = 0;
        double val = 0.0;
#if SUGENO
        double wr[NR], prod[NR], tot, num;
        for (r = 0; r < NR; r++) {
            int c = cons[r][o];
            double z;
            wr[r] = c >= 0 ? w[r] : 0.0;
            if (c < 0) c = 0;
            if (out_type[s0 + c] == 5) {
                z = out_params[s0 + c][NI];
            } else {
                z = 0.0;
                for (i = 0; i < NI; i++) z += x[i] * out_params[s0 + c][i];
                z = z + out_params[s0 + c][NI];
            }
            prod[r] = wr[r] * z;
        }
        tot = psum(wr, NR);
        num = psum(prod, NR);
        if (tot > 0) { ok = 1; val = DEFUZZ == 6 ? num : num / tot; }
        (void)K;
#else
        double acts[KMAX];
        int k;
        for (k = 0; k < K; k++) acts[k] = 0.0;
        for (r = 0; r < NR; r++)
            for (k = 0; k < K; k++) {
                double v = w[r] * (cons[r][o] == k ? 1.0 : 0.0);
                if (AGG == 0) acts[k] = v > acts[k] ? v : acts[k]; else acts[k] += v;
            }
#if DEFUZZ == 5
        {
            double c[KMAX], tot;
            tot = psum(acts, K);
            for (k = 0; k < K; k++) c[k] = acts[k] * centre(out_type[s0 + k], out_params[s0 + k]);
            if (tot > 0) { ok = 1; val = psum(c, K) / tot; }
        }
#elif EXACT
        ok = exact_centroid(s0, K, acts, out_range[o][0], out_range[o][1], &val);
#else
        {
            double y[RES], g[RES], tmp[RES];
            double lo = out_range[o][0], hi = out_range[o][1], step = (hi - lo) / (RES - 1);
            int n;
            for (n = 0; n < RES; n++) y[n] = n * step + lo;
            y[RES - 1] = hi;
            for (n = 0; n < RES; n++) {
                double best = 0.0;
#if AGG == 0 || (AGG == 1 && IMP == 1)
                for (k = 0; k < K; k++) {
                    double u = mu(out_type[s0 + k], out_params[s0 + k], y[n]);
                    double v = IMP == 0 ? (acts[k] < u ? acts[k] : u) : acts[k] * u;
                    if (k == 0) best = v;
                    else if (AGG == 0) best = v > best ? v : best;
                    else best += v;
                }
#else
                best = 0.0;
                for (r = 0; r < NR; r++) {
                    int c = cons[r][o];
                    double u = c >= 0 ? mu(out_type[s0 + c], out_params[s0 + c], y[n]) : 0.0;
                    double wv = c >= 0 ? w[r] : 0.0;
                    double v = IMP == 0 ? (wv < u ? wv : u) : wv * u;
                    if (AGG == 1) best += v; else best += log1m(v);
                }
                if (AGG != 1) best = -expm1(best);
#endif
                g[n] = best;
            }
            ok = defuzz_grid(y, g, tmp, &val);
        }
#endif
#endif
        out[o] = ok ? val : dflt[o];
    }
}
"""


def _arr(values, fmt=repr) -> str:
    return "{" + ", ".join(fmt(v) for v in values) + "}"


def _d(v: float) -> str:
    v = float(v)
    if not math.isfinite(v):
        raise ExportError(f"c: cannot write the non-finite number {v}")
    s = repr(v)
    return s if any(ch in s for ch in ".en") else s + ".0"


#: characters a name may keep verbatim inside a C comment: no ``*``, ``/`` (no ``*/`` or ``/*``), no ``\``
#: (no line splice), no ``?`` (no trigraph such as ``??/``), no control character
_COMMENT_SAFE = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789 _-.,:;+=()[]{}<>!@#$%^&|~'")


def comment_text(name: str) -> str:
    r"""A name for a C comment, every other character as a ``\xHH`` / ``\uHHHH`` / ``\UHHHHHHHH`` escape and
    the whole in double quotes: it can never end the comment or splice a line."""
    out = []
    for ch in name:
        o = ord(ch)
        out.append(ch if ch in _COMMENT_SAFE else f"\\x{o:02x}" if o < 0x80 else
                   f"\\u{o:04x}" if o < 0x10000 else f"\\U{o:08x}")
    return '"' + "".join(out) + '"'


def to_string(spec: FisSpec, name: str | None = None) -> str:
    """A C99 translation unit defining ``void <name>_eval(const double *in, double *out)``."""
    name = name or spec.name
    if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name):
        raise ExportError(f"c: {name!r} is not a C identifier")
    D = fis_data(spec)
    n_in, n_out, R = D["n_in"], D["n_out"], len(D["ante"])
    in_terms = [t for v in D["in_terms"] for t in v]
    out_terms = [t for v in D["out_terms"] for t in v]
    kmax = max(len(v) for v in D["out_terms"])
    in_start = [0]
    for v in D["in_terms"]:
        in_start.append(in_start[-1] + len(v))
    out_start = [0]
    for v in D["out_terms"]:
        out_start.append(out_start[-1] + len(v))
    kw = len(out_terms[0][1])
    ins = ", ".join(comment_text(display(v)) for v in spec.inputs)
    outs = ", ".join(comment_text(display(v)) for v in spec.outputs)
    lines = [
        f"/* FIS {comment_text(display(spec))} exported by gfstool {__version__}.",
        f" * void {name}_eval(const double *in, double *out): in[{n_in}] = ({ins}),",
        f" * out[{n_out}] = ({outs}). Equal to gfstool.fis.evaluate to a few ulps.",
        " * C99, no dynamic allocation; compile with e.g. gcc -std=c99 -O2 -c file.c and link with -lm. */",
        "#include <math.h>",
        "#include <stdlib.h>",
        "",
        f"void {name}_eval(const double *in, double *out);",
        "",
        f"#define NI {n_in}", f"#define NO {n_out}", f"#define NR {R}", f"#define KMAX {kmax}",
        "#define NCAND (4 * KMAX + 2 * KMAX * KMAX + 4 * KMAX * KMAX + 2)",
        f"#define RES {D['resolution']}", f"#define SUGENO {int(D['sugeno'])}", f"#define EXACT {int(D['exact'])}",
        f"#define CLIP {int(D['clip'])}", f"#define AND_OP {D['and_op']}", f"#define OR_OP {D['or_op']}",
        f"#define IMP {D['imp_op']}", f"#define AGG {D['agg_op']}", f"#define DEFUZZ {D['defuzz_op']}",
        "",
        f"static const double in_range[NI][2] = {_arr(D['in_range'], lambda p: _arr(p, _d))};",
        f"static const int in_start[NI + 1] = {_arr(in_start, str)};",
        f"static const int in_type[{len(in_terms)}] = {_arr([t for t, _ in in_terms], str)};",
        f"static const double in_params[{len(in_terms)}][4] = {_arr([p for _, p in in_terms], lambda p: _arr(p, _d))};",
        f"static const double out_range[NO][2] = {_arr(D['out_range'], lambda p: _arr(p, _d))};",
        f"static const double dflt[NO] = {_arr(D['default'], _d)};",
        f"static const int out_start[NO + 1] = {_arr(out_start, str)};",
        f"static const int out_type[{len(out_terms)}] = {_arr([t for t, _ in out_terms], str)};",
        f"static const double out_params[{len(out_terms)}][{kw}] = "
        f"{_arr([p for _, p in out_terms], lambda p: _arr(p, _d))};",
        f"static const int ante[NR][NI] = {_arr(D['ante'], lambda r: _arr(r, str))};",
        f"static const int neg[NR][NI] = {_arr(D['neg'], lambda r: _arr([int(v) for v in r], str))};",
        f"static const int conn[NR] = {_arr(D['conn'], str)};",
        f"static const double weight[NR] = {_arr(D['weight'], _d)};",
        f"static const int cons[NR][NO] = {_arr(D['cons'], lambda r: _arr(r, str))};",
    ]
    return "\n".join(lines) + "\n" + _ENGINE.replace("@NAME@", name)


__all__ = ["NAME", "SUFFIXES", "IMPORTABLE", "DESCRIPTION", "to_string"]
