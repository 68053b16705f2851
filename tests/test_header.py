"""The generated header needs no guessing: a C caller sizes every array from its macros, calls every
function under the strict flags, and may update in place (outputs aliasing inputs), as documented.
The example firmware loop in examples/ builds and runs."""
import re
import subprocess

import pytest

import codegen
from codegen.export.catalog import all_exports
from codegen.tools import SINGLE_C_FLAGS, STRICT_C_FLAGS

from conftest import CLAIM_CASES
from tools import REPO, require_tools

def _caller_source(exports, prefix: str) -> str:
    """A C program that declares every array from the header's macros, calls every flat function
    once with separate outputs and once with each output aliased onto a same-sized input, and
    exits non-zero when a call fails, an output is not finite, or aliasing changes a result."""
    real = f"{prefix.lower()}_real"
    lines = ['#include <math.h>', '#include <stdio.h>', '#include <string.h>', f'#include "{prefix.lower()}.h"',
             "static int failures;",
             f"static void fill({real} *v, int n, int seed) {{",
             "  int i;",
             f"  for (i = 0; i < n; i++) v[i] = ({real})(0.1 * ((i * 7 + seed * 3) % 11) - 0.45);",
             "}",
             f"static void finite(const {real} *v, int n, const char *what) {{",
             "  int i;",
             "  for (i = 0; i < n; i++) if (!isfinite(v[i])) { printf(\"not finite: %s[%d]\\n\", what, i); failures++; }",
             "}", "int main(void) {"]
    for e in exports:
        f = e.function
        macro = f.name().upper()
        ins = [f"{macro}_{p.name.upper()}_SIZE" for p in e.inputs]
        outs = [f"{macro}_{p.name.upper()}_SIZE" for p in e.outputs]
        lines.append("  {")
        lines += [f"    static {real} in{k}[{s}];" for k, s in enumerate(ins)]
        lines += [f"    static {real} out{k}[{s}], ref{k}[{s}];" for k, s in enumerate(outs)]
        lines += [f"    (void)out{k};" for k in range(len(outs))]
        lines += [f"    fill(in{k}, {s}, {k});" for k, s in enumerate(ins)]
        if "mode" in f.name_in():
            k = f.name_in().index("mode")
            lines.append(f"    {{ static const {real} mode[{ins[k]}] = {prefix}_MODE_EXTENDED_OBSERVER;"
                         f" memcpy(in{k}, mode, sizeof mode); }}")
        call = lambda outputs: (f"    if ({f.name()}_eval({', '.join(f'in{k}' for k in range(len(ins)))}, "
                                f"{', '.join(outputs)}) != 0) {{ printf(\"{f.name()} failed\\n\"); failures++; }}")
        lines.append(call([f"ref{k}" for k in range(len(outs))]))
        lines += [f'    finite(ref{k}, {s}, "{f.name()}.{p.name}");' for k, (s, p) in enumerate(zip(outs, e.outputs))]
        for k, p in enumerate(e.outputs):
            same = [j for j, q in enumerate(e.inputs) if f.numel_in(j) == f.numel_out(k)]
            if not same:
                continue
            j = same[-1]
            lines.append("    {")
            lines.append(f"      static {real} keep[{ins[j]}];")
            lines.append(f"      memcpy(keep, in{j}, sizeof keep);")
            lines.append(call([f"in{j}" if m == k else f"out{m}" for m in range(len(outs))]).replace("    if", "      if"))
            lines.append(f"      if (memcmp(in{j}, ref{k}, sizeof keep) != 0) {{ printf(\"{f.name()}: output "
                         f"{p.name} aliased onto input {e.inputs[j].name} differs\\n\"); failures++; }}")
            lines.append(f"      memcpy(in{j}, keep, sizeof keep);")
            lines.append("    }")
        lines.append("  }")
    lines += ['  printf("%d failures\\n", failures);', "  return failures != 0;", "}"]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("arm,precision", CLAIM_CASES)
def test_every_function_callable_from_header_macros_and_alias_safe(generated_arms, arm, precision, tmp_path):
    """On every kind of arm (conftest.CLAIM_ARMS): runtime parameters, a vehicle, a URDF chain."""
    require_tools("gcc")
    setup, folder = generated_arms(arm, precision)
    exports = all_exports(setup)
    src = tmp_path / "caller.c"
    src.write_text(_caller_source(exports, setup.arm.name.upper()))
    flags = [*STRICT_C_FLAGS, *(SINGLE_C_FLAGS if precision == "float" else ())]
    exe = tmp_path / "caller"
    proc = subprocess.run(["gcc", *flags, "-O2", f"-I{folder}", "-o", str(exe), str(src),
                           *map(str, sorted(folder.glob("*.c"))), "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0 and not proc.stderr, f"the caller does not build strictly:\n{proc.stderr}"
    run = subprocess.run([str(exe)], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout
    calls = len(re.findall(r"_eval\(", src.read_text()))
    assert calls > 2 * len(exports), f"only {calls} calls for {len(exports)} functions: aliasing cases missing"


def test_flat_prototypes_take_exactly_the_inputs_and_outputs():
    """No work array is left of CasADi's ABI: each NAME_eval's parameters are the function's inputs then
    its outputs, by name, and no _WORK_SIZE / _SZ_W / _SZ_IW macro remains."""
    header = (REPO / "generated" / "puma3" / "puma3.h").read_text()
    leftovers = re.findall(r"#define \w+_(?:WORK_SIZE|SZ_W|SZ_IW)\b", header)
    assert not leftovers, f"work-array macros left in puma3.h: {leftovers[:3]}"
    exports = all_exports(codegen.default_setup())
    for e in exports:
        f = e.function
        proto = re.search(rf"int {f.name()}_eval\((.*?)\);", header, re.S)
        assert proto, f"no prototype of {f.name()}_eval in puma3.h"
        params = re.findall(r"(\w+)\[\d+\]", proto.group(1))
        expected = list(f.name_in()) + list(f.name_out())
        assert params == expected, f"{f.name()}_eval takes {params}, expected {expected}"


def test_header_states_period_joints_and_modes():
    header = (REPO / "generated" / "puma3" / "puma3.h").read_text()
    setup = codegen.default_setup()
    period = float(re.search(r"#define PUMA3_CONTROL_PERIOD (\S+)", header).group(1))
    assert period == setup.controller.control_period
    assert "#define PUMA3_JOINT_IS_PRISMATIC { 0, 0, 0 }" in header
    for mode in ("PID", "SACD", "SACD_OBSERVER", "EXTENDED_OBSERVER"):
        assert f"#define PUMA3_MODE_{mode} {{" in header
    assert "u_limit" in header and "0 or negative: no limit" in header
    assert "outputs may alias inputs" in header


def test_example_firmware_loop_builds_and_runs(tmp_path):
    require_tools("cmake", "gcc")
    build = tmp_path / "build"
    for cmd in (["cmake", "-S", str(REPO / "examples" / "firmware_loop"), "-B", str(build),
                 "-DCMAKE_BUILD_TYPE=Release"], ["cmake", "--build", str(build)]):
        proc = subprocess.run(cmd, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    run = subprocess.run([str(build / "firmware_loop")], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    worst = float(re.search(r"worst tracking error ([\d.eE+-]+) rad", run.stdout).group(1))
    assert worst < 0.01, run.stdout
