#!/usr/bin/python3
"""Derive the skid-steer model and its derivatives symbolically and write plain C99.

Usage: generate.py --out DIR    (writes DIR/skid_model_gen.h and DIR/skid_model_gen.c)

Run with Debian's python3-sympy (1.11): the checked-in output must match CI byte for byte, so the
output has no timestamps or paths and the script re-executes itself with a fixed hash seed (SymPy's
CSE and printing order can depend on set/dict iteration order).
See codegen/README.md for the model, the function list and the memory layout.
"""
import argparse
import os
import sys

if os.environ.get("PYTHONHASHSEED") != "0":
    env = dict(os.environ, PYTHONHASHSEED="0")
    os.execve(sys.executable, [sys.executable] + sys.argv, env)

import sympy as sp  # noqa: E402
from sympy.printing.c import C99CodePrinter  # noqa: E402

PREFIX = "skid_gen_"
# |u| is smoothed as sqrt(u^2 + eps^2) with eps = EPS_FRACTION * dzw, so g is C-infinity at u = 0.
EPS_FRACTION = sp.Rational(1, 10)


# --- the symbolic model -------------------------------------------------------------------------
def vec(name, n):
    return sp.Matrix(sp.symbols(f"{name}[0:{n}]", real=True))


p = vec("p", 7)          # r, c, dz, dzw, sv, chi, kl (run-time slip: docs/estimation.md)
x = vec("x", 3)          # px, py, alpha
u = vec("u", 2)          # wR, wL
dt = sp.Symbol("dt", real=True)
lam = vec("lambda", 3)   # multipliers of the step
xr = vec("xr", 3)        # reference pose
xrd = vec("xrd", 3)      # reference pose rate
uref = vec("uref", 2)    # reference wheel speeds
wp = vec("wp", 3)        # sqrt pose weights
wr = vec("wr", 3)        # sqrt rate weights
we = vec("we", 2)        # sqrt effort weights
mult = vec("m", 8)       # multipliers of the residual
z = sp.Matrix.vstack(x, u)

r_m, c_m, dz, dzw, sv, chi, kl = p


def dead_zone(w):
    """Smooth dead-zone step g(w) = w * s(w), s = logistic((|w|_eps - dz) / dzw).

    The logistic is written with tanh, which never overflows (exp would for dz/dzw > ~700).
    g is odd, g(0) = 0, monotone, ~0 for |w| << dz and ~w for |w| >> dz.
    """
    eps = EPS_FRACTION * dzw
    absw = sp.sqrt(w**2 + eps**2)
    s = (1 + sp.tanh((absw - dz) / (2 * dzw))) / 2
    return w * s


# The model uses g only through undefined functions G_i(u_i); after differentiation G, G' and G''
# become the C variables g_<i>, dg_<i>, ddg_<i>, computed by dead_zone_c() below. (SymPy's CSE
# does not share tanh terms well, and this keeps every derivative's dead-zone part to a few lines.)
G = [sp.Function(f"G{i}") for i in range(2)]
g_sym = [[sp.Symbol(f"g_{i}"), sp.Symbol(f"dg_{i}"), sp.Symbol(f"ddg_{i}")] for i in range(2)]


def dead_zone_c(i, order):
    """C lines for g(u_i) and its derivatives up to `order`, by the chain rule written out."""
    eps2 = (EPS_FRACTION * dzw) ** 2
    a, T, h1, T1, h2, T2 = sp.symbols(f"a_{i} T_{i} h1_{i} T1_{i} h2_{i} T2_{i}")
    g0, g1, g2 = g_sym[i]
    w = u[i]
    lines = [(a, sp.sqrt(w**2 + eps2)),                     # smoothed |w|
             (T, sp.tanh((a - dz) / (2 * dzw))),             # 2 s - 1
             (g0, w * (1 + T) / 2)]
    if order >= 1:
        lines += [(h1, w / (2 * dzw * a)),                   # d/dw of tanh's argument
                  (T1, (1 - T**2) * h1),
                  (g1, (1 + T) / 2 + w * T1 / 2)]
    if order >= 2:
        lines += [(h2, eps2 / (2 * dzw * a**3)),
                  (T2, -2 * T * T1 * h1 + (1 - T**2) * h2),
                  (g2, T1 + w * T2 / 2)]
    return lines


def check_dead_zone_c():
    """Generation-time self-check: the written-out chain rule equals SymPy's derivatives."""
    vals = {p[2]: sp.Rational(1, 20), p[3]: sp.Rational(1, 100)}
    for w0 in (sp.Rational(-7, 100), sp.Rational(1, 1000), sp.Rational(3, 50), sp.Rational(2)):
        ref = dead_zone(u[0])
        refs = [ref, sp.diff(ref, u[0]), sp.diff(ref, u[0], 2)]
        env = dict(vals)
        env[u[0]] = w0
        got = {}
        for s, e in dead_zone_c(0, 2):
            got[s] = sp.N(e.subs(got).subs(env), 30)
        for k in range(3):
            err = abs(sp.N(refs[k].subs(env), 30) - got[g_sym[0][k]])
            if err > 1e-20:
                sys.exit(f"generate.py: dead-zone derivative {k} self-check failed ({err})")


def rate_from_g(alpha, gR, gL):
    # Slip as the simulated plant and the estimator model it (docs/estimation.md): sv scales the
    # wheel radius (longitudinal slip), chi divides the yaw rate (ICR expansion), kl makes a side
    # velocity kl * v * w (lateral slip). sv = chi = 1, kl = 0 is the plain kinematic model.
    v = sv * r_m / 2 * (gR + gL)
    w = sv * r_m / (2 * c_m * chi) * (gR - gL)
    vy = kl * v * w
    ca, sa = sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix([v * ca - vy * sa, v * sa + vy * ca, w])


g = sp.Matrix([G[0](u[0]), G[1](u[1])])


def rate(xx):
    return rate_from_g(xx[2], g[0], g[1])


f = rate(x)


def euler(xx):
    return xx + dt * rate(xx)


def rk4(xx):
    k1 = rate(xx)
    k2 = rate(xx + dt / 2 * k1)
    k3 = rate(xx + dt / 2 * k2)
    k4 = rate(xx + dt * k3)
    return xx + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def contracted_hessian(F, weights):
    s = sum((weights[i] * F[i] for i in range(F.shape[0])), sp.Integer(0))
    return sp.hessian(s, list(z))


# --- C printing -----------------------------------------------------------------------------------
class Printer(C99CodePrinter):
    """C99 with small integer powers as products (pow() is slow and not needed)."""

    def _print_Pow(self, expr):
        b, e = expr.as_base_exp()
        if e.is_Integer and 1 < abs(int(e)) <= 4:
            prod = "*".join([self.parenthesize(b, 100)] * abs(int(e)))
            return f"({prod})" if e > 0 else f"(1.0/({prod}))"
        if e == -1:
            return f"(1.0/{self.parenthesize(b, 100)})"
        return super()._print_Pow(expr)


printer = Printer()


def flat(m):
    """Column-major flattening (Eigen's default storage order)."""
    m = sp.Matrix(m)
    return [m[i, j] for j in range(m.shape[1]) for i in range(m.shape[0])]


def replace_dead_zone(e):
    m = {}
    for i in range(2):
        Gi = G[i](u[i])
        m[sp.Derivative(Gi, (u[i], 2))] = g_sym[i][2]
        m[sp.Derivative(Gi, u[i])] = g_sym[i][1]
        m[Gi] = g_sym[i][0]
    return sp.sympify(e).xreplace(m)


def c_function(name, doc, inputs, outputs):
    """inputs: list of (c_name, size or None for a scalar); outputs: list of (c_name, exprs)."""
    args = [f"double {n}" if sz is None else f"const double* {n}" for n, sz in inputs]
    args += [f"double* {n}" for n, _ in outputs]
    proto = f"void {PREFIX}{name}({', '.join(args)})"
    exprs = [replace_dead_zone(e) for _, es in outputs for e in es]
    free = set().union(*(e.free_symbols for e in exprs))
    body = []
    for i in range(2):
        order = max((k for k in range(3) if g_sym[i][k] in free), default=-1)
        if order >= 0:
            body += [f"  const double {printer.doprint(s)} = {printer.doprint(e)};"
                     for s, e in dead_zone_c(i, order)]
    tmps = sp.numbered_symbols("t")
    repl, red = sp.cse(exprs, symbols=tmps, optimizations="basic")
    body += [f"  const double {printer.doprint(s)} = {printer.doprint(e)};" for s, e in repl]
    k = 0
    for n, es in outputs:
        for i in range(len(es)):
            body.append(f"  {n}[{i}] = {printer.doprint(red[k])};")
            k += 1
    comment = "".join(f"/* {line} */\n" if line else "" for line in doc.splitlines())
    return comment + proto + ";\n", comment + proto + " {\n" + "\n".join(body) + "\n}\n"


def functions():
    X = [("x", 3), ("u", 2), ("p", 7)]
    out = []
    out.append(c_function(
        "effective", "Effective wheel speeds g(u) after the smooth dead-zone step: g[2].",
        [("u", 2), ("p", 7)], [("g", list(g))]))
    out.append(c_function(
        "rate", "World-frame pose rate f(x, u) = Ad(G) J g(u): f[3].",
        X, [("f", list(f))]))
    out.append(c_function(
        "rate_jac", "f[3], dfdx[3x3] = df/dx, dfdu[3x2] = df/du (column-major).",
        X, [("f", list(f)), ("dfdx", flat(f.jacobian(x))), ("dfdu", flat(f.jacobian(u)))]))
    for integ, F in (("euler", euler(x)), ("rk4", rk4(x))):
        out.append(c_function(
            f"{integ}_step", f"{integ} step over dt: xn[3] = F(x, u).",
            X + [("dt", None)], [("xn", list(F))]))
        out.append(c_function(
            f"{integ}_step_jac",
            f"{integ} step: xn[3], A[3x3] = dF/dx, B[3x2] = dF/du (column-major).",
            X + [("dt", None)],
            [("xn", list(F)), ("A", flat(F.jacobian(x))), ("B", flat(F.jacobian(u)))]))
        out.append(c_function(
            f"{integ}_step_hess",
            f"{integ} step: H[5x5] = sum_i lambda_i d2F_i/dz2, z = [x; u] (symmetric).",
            X + [("dt", None), ("lambda", 3)], [("H", flat(contracted_hessian(F, lam)))]))
    res_inputs = [("xr", 3), ("xrd", 3), ("uref", 2), ("wp", 3), ("wr", 3), ("we", 2)]
    res = sp.Matrix.vstack(
        sp.Matrix([wp[i] * (x[i] - xr[i]) for i in range(3)]),
        sp.Matrix([wr[i] * (f[i] - xrd[i]) for i in range(3)]),
        sp.Matrix([we[i] * (u[i] - uref[i]) for i in range(2)]))
    out.append(c_function(
        "residual",
        "Stage residual r[8] = [wp.*(x - xr); wr.*(f(x,u) - xrd); we.*(u - uref)],\n"
        "J[8x5] = dr/d[x; u] (column-major). wp, wr, we are sqrt weights.",
        X + res_inputs,
        [("r", list(res)), ("J", flat(res.jacobian(z)))]))
    # One stage of the SQP linearisation in one call: step, its Jacobians and the residual with
    # its Jacobian share g(u), g'(u), sin and cos (half the transcendental calls of two calls).
    for integ, F in (("euler", euler(x)), ("rk4", rk4(x))):
        out.append(c_function(
            f"{integ}_stage",
            f"{integ} step and stage residual at once: xn[3], A[3x3], B[3x2] as {integ}_step_jac,\n"
            "r[8], J[8x5] as residual (column-major).",
            X + [("dt", None)] + res_inputs,
            [("xn", list(F)), ("A", flat(F.jacobian(x))), ("B", flat(F.jacobian(u))),
             ("r", list(res)), ("J", flat(res.jacobian(z)))]))
    # Only the rate rows are nonlinear, so the Hessian needs wr and m only (not the references).
    out.append(c_function(
        "residual_hess",
        "H[5x5] = sum_i m_i d2r_i/d[x; u]^2 (symmetric); only wr and m[3..5] matter.",
        X + [("wr", 3), ("m", 8)], [("H", flat(contracted_hessian(res, mult)))]))
    return out


HEADER_COMMENT = f"""\
/* generated by codegen/generate.py (sympy {sp.__version__}), do not edit.
 *
 * Skid-steer kinematics on SE(2) with a smooth dead-zone step (see codegen/README.md).
 *   p = [r, c, dz, dzw, sv, chi, kl]: wheel radius [m], half track [m], dead-zone threshold
 *       [rad/s] and smoothness [rad/s] (dzw > 0), radius scale, ICR expansion (chi > 0) and
 *       lateral slip gain [s/rad] (run-time slip);  x = [px, py, alpha];  u = [wR, wL] [rad/s].
 *   g(w) = w * (1 + tanh((sqrt(w^2 + (dzw/10)^2) - dz) / (2 dzw))) / 2
 *   v = sv r/2 (gR + gL), w = sv r/(2 c chi) (gR - gL), vy = kl v w,
 *   f = [v cos(alpha) - vy sin(alpha), v sin(alpha) + vy cos(alpha), w].
 * Matrices are stored COLUMN-MAJOR (Eigen's default): M[i + rows*j] = M(i, j).
 * Hessians are with respect to z = [x; u] (5x5, symmetric). No allocation, no state. */
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="output folder")
    args = ap.parse_args()
    check_dead_zone_c()
    fns = functions()
    h = [HEADER_COMMENT, "#ifndef SKID_MODEL_GEN_H\n#define SKID_MODEL_GEN_H\n\n",
         "#ifdef __cplusplus\nextern \"C\" {\n#endif\n\n"]
    h += [decl + "\n" for decl, _ in fns]
    h += ["#ifdef __cplusplus\n}  /* extern \"C\" */\n#endif\n\n#endif  /* SKID_MODEL_GEN_H */\n"]
    c = [HEADER_COMMENT, "#include \"skid_model_gen.h\"\n\n#include <math.h>\n\n"]
    c += ["\n".join(defn for _, defn in fns)]
    os.makedirs(args.out, exist_ok=True)
    for name, text in (("skid_model_gen.h", "".join(h)), ("skid_model_gen.c", "".join(c))):
        with open(os.path.join(args.out, name), "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)


if __name__ == "__main__":
    main()
