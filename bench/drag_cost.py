"""What the transverse drag moments of one link cost, by removal: the emitted C of the moment
function (closed form, its two formulas alone, ten slices) timed in a loop over 64 link states,
then the same C with every log, every sqrt or every division replaced by its argument (a throw-away
build that computes nonsense at the cost of the rest). Throughput (independent calls) and latency
(each call's input depends on the previous output); all builds in one run, gcc -O2 -std=c99
-fno-math-errno as the product.
    python bench/drag_cost.py"""
import re
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from codegen.export.c_emitter import c_function
from codegen.export.ir import kernel
from codegen.model import fluid as fl
from codegen.perf.drag_accuracy import link_constants, moment_function

REMOVALS = {"as emitted": None, "log removed": (r"= log\((r\d+)\)", r"= (\1)"),
            "sqrt removed": (r"= sqrt\((r\d+)\)", r"= (\1)"), "divisions removed": (r" / (r\d+);", r" * \1;")}

MAIN = r"""
#define NS 64
static double in[NS][4];
static volatile double sink;
typedef void (*fn)(const double *, const double *, const double *, const double *, double *);
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec * 1e9 + t.tv_nsec; }
static void bench(const char *name, fn f) {
  double o[3], acc = 0, t0, tt = 1e30, tl = 1e30;
  long k, n = 2000000;
  int r;
  for (r = 0; r < 5; r++) {
    t0 = now();
    for (k = 0; k < n; k++) { const double *v = in[k % NS]; f(v, v + 1, v + 2, v + 3, o); acc += o[0]; }
    t0 = (now() - t0) / n; if (t0 < tt) tt = t0;
  }
  for (r = 0; r < 5; r++) {
    double x = in[0][0];
    t0 = now();
    for (k = 0; k < n; k++) { const double *v = in[k % NS]; double uu = v[0] + 1e-30 * x; f(&uu, v + 1, v + 2, v + 3, o); x = o[0]; }
    t0 = (now() - t0) / n; if (t0 < tl) tl = t0; acc += x;
  }
  sink = acc;
  printf("%s %.1f %.1f\n", name, tt, tl);
}
int main(void) {
  unsigned s = 1; int i, j;
  for (i = 0; i < NS; i++) {   /* u in [-0.5, 0.5]^2 m/s, w in [-1.5, 1.5]^2 rad/s, link along z */
    double u[2], w[2], b[2];
    for (j = 0; j < 2; j++) {
      s = s * 1103515245u + 12345u; u[j] = (s >> 8) / 16777216.0 - 0.5;
      s = s * 1103515245u + 12345u; w[j] = 3 * ((s >> 8) / 16777216.0 - 0.5);
    }
    b[0] = w[1]; b[1] = -w[0];
    in[i][0] = u[0] * u[0] + u[1] * u[1]; in[i][1] = u[0] * b[0] + u[1] * b[1];
    in[i][2] = b[0] * b[0] + b[1] * b[1]; in[i][3] = u[0] * w[0] + u[1] * w[1];
  }
"""


def emit(name: str, f: ca.Function) -> str:
    body = c_function(kernel(f), "double")
    return (f"static void {name}(const double *i0, const double *i1, const double *i2, const double *i3, double *o0) {{\n"
            + "".join(f"  double {n};\n" for n in body["locals"]) + "".join(f"  (void){n};\n" for n in body["unused"])
            + "".join(f"  {line}\n" for line in body["body"] + body["stores"]) + "}\n")


def functions() -> dict[str, ca.Function]:
    """The closed form, each of its two formulas with the exact linear part, and ten slices."""
    consts = link_constants()
    zero = lambda *args: (0, 0, 0)   # noqa: E731
    fns = {"closed form": moment_function("closed_form", *consts), "slices N=10": moment_function("slices", *consts)}
    for label, name in (("antiderivatives only", "split_gauss_moments"), ("Gauss points only", "antiderivative_moments")):
        saved = getattr(fl, name)
        setattr(fl, name, zero)
        try:
            fns[label] = moment_function("closed_form", *consts)
        finally:
            setattr(fl, name, saved)
    return fns


def main() -> None:
    fns = functions()
    source = "".join(emit(f"f{i}", f) for i, f in enumerate(fns.values()))
    calls = "".join(f'  bench("{label}", f{i});\n' for i, label in enumerate(fns))
    rows = {}
    with tempfile.TemporaryDirectory() as t:
        for removal, rule in REMOVALS.items():
            code = source if rule is None else re.sub(rule[0], rule[1], source)
            src = Path(t) / "drag_cost.c"
            src.write_text("#define _POSIX_C_SOURCE 199309L\n#include <math.h>\n#include <stdio.h>\n#include <time.h>\n"
                           + code + MAIN + calls + "  return 0;\n}\n")
            exe = Path(t) / "drag_cost"
            subprocess.run(["gcc", "-O2", "-std=c99", "-fno-math-errno", "-o", str(exe), str(src), "-lm"], check=True)
            for line in subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.splitlines():
                label, tput, lat = line.rsplit(" ", 2)
                rows.setdefault(label, {})[removal] = (float(tput), float(lat))
    print("ns per call of one link's moments, throughput / latency")
    print("| moments | " + " | ".join(REMOVALS) + " |")
    print("|---" * (len(REMOVALS) + 1) + "|")
    for label, r in rows.items():
        print(f"| {label} | " + " | ".join(f"{r[k][0]:.1f} / {r[k][1]:.1f}" for k in REMOVALS) + " |")


if __name__ == "__main__":
    main()
