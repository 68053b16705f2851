"""Issue 20's reproducers through the command line: every bad arm file, URDF and trajectory example
exits 2 with one ``error:`` message naming the field, no traceback, and nothing in --out.

The CLI's ``main`` runs in-process (one Python start for the whole file); one case runs as
``python -m codegen`` to check the process's own exit status."""
import struct
import subprocess
import sys

import pytest

from codegen.commands.cli import main

from arms import default_dict, to_toml
from tools import REPO

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")


@pytest.fixture
def urdf_reader():
    """The URDF cases need yourdfpy (the urdf extra); the arm-file and trajectory cases need nothing."""
    pytest.importorskip("yourdfpy")

INERTIAL = '<inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>'


def refused(args, capsys, out, fragment):
    """Run the CLI; assert exit 2, one error message containing ``fragment``, no traceback, no --out."""
    code = main(args)
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert code == 2, f"exit {code}, expected 2: {err}"
    assert len(errors) == 1, f"{len(errors)} 'error:' lines, expected 1: {err}"
    assert "Traceback" not in err, err
    assert fragment in err, f"{fragment!r} not in: {err}"
    assert not out.exists(), f"{out} was created"
    return err


def arm_file(tmp_path, mutate, text=None):
    d = default_dict()
    if mutate is not None:
        mutate(d)
    path = tmp_path / "arm.toml"
    path.write_text(text if text is not None else to_toml(d))
    return path


def _link(i, **values):
    return lambda d: d["link"][i].update(values)


ARM_CASES = {                                    # issue 20: numbers Python cannot hold; NaN code or hangs
    "400-digit integer": (_link(0, mass=10 ** 399), "'link[0].mass'"),
    "radius 1e200": (_link(0, radius=1e200), "'link[0].radius'"),
    "length 1e-200": (_link(1, length=1e-200), "'link[1].length'"),
    "radius 1e-300": (_link(2, radius=1e-300), "'link[2].radius'"),
    "d 1e308": (_link(0, d=1e308), "'link[0].d'"),
    "axis overflowing to zero": (_link(1, axis=[1e308, 1e308, 0.0]), "'link[1].axis'"),
    "slices 2^63-1": (lambda d: d.update(slices=9223372036854775807), "'slices'"),
    "mass 1e308": (_link(1, mass=1e308), "'link[1].mass'"),
    "com 1e308": (_link(1, com=[1e308, 0.0, 0.0]), "'link[1].com'"),
    "density 1e308": (lambda d: d.setdefault("fluid", {}).update(density=1e308), "'fluid.density'"),
    "gravity 1e308": (lambda d: d.update(gravity=[0.0, 0.0, -1e308]), "'gravity'"),
    "name of 1 MB": (lambda d: d.update(name="a" * 2 ** 20), "at most 64 characters"),
    "products overflow float": (lambda d: (d.setdefault("fluid", {}).update(density=1e6), d["link"][1].update(
        radius=1e6, length=1e6, fluid={"cd_transverse": 1e6, "cd_axial": 1e6})), "finite when link[1]"),
}


@pytest.mark.parametrize("case", ARM_CASES)
def test_bad_arm_file_is_refused_through_the_cli(case, tmp_path, capsys):
    mutate, fragment = ARM_CASES[case]
    path = arm_file(tmp_path, mutate)
    out = tmp_path / "out"
    err = refused(["generate", str(path), "--out", str(out)], capsys, out, fragment)
    assert len(err) < 2000, f"message of {len(err)} characters"


def test_integer_of_5000_digits_is_a_toml_message(tmp_path, capsys):
    path = arm_file(tmp_path, None, default_dict_text().replace("mass = ", "mass = " + "9" * 5000 + " #", 1))
    refused(["generate", str(path), "--out", str(tmp_path / "out")], capsys, tmp_path / "out", "not valid TOML")


def default_dict_text():
    return to_toml(default_dict())


def test_process_exit_status_is_2(tmp_path):
    path = arm_file(tmp_path, _link(0, mass=10 ** 399))
    proc = subprocess.run([sys.executable, "-m", "codegen", "generate", str(path), "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert "an integer of about 400 digits" in proc.stderr, proc.stderr
    assert not (tmp_path / "out").exists()


# -- URDF ------------------------------------------------------------------------------------

def urdf_text(links, joints, name="r"):
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n{links}\n{joints}\n</robot>\n'


def link(name, inertial=INERTIAL, geometry=""):
    collision = f"<collision><geometry>{geometry}</geometry></collision>" if geometry else ""
    return f'<link name="{name}">{inertial}{collision}</link>'


def joint(name, parent, child):
    return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            '<origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>')


def two_links(inertial=INERTIAL, geometry=""):
    return urdf_text(link("a") + link("b", inertial, geometry), joint("j1", "a", "b"))


def binary_stl(triangles: int, claimed: int | None = None) -> bytes:
    head = b"\0" * 80 + struct.pack("<I", triangles if claimed is None else claimed)
    facet = struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0)
    return head + facet * triangles


def mesh(filename):
    return f'<mesh filename="{filename}"/>'


URDF_CASES = {
    "joint cycle": (urdf_text(link("r") + link("x") + link("a") + link("b") + link("c"),
                              joint("j0", "r", "x") + joint("j1", "a", "b") + joint("j2", "b", "c")
                              + joint("j3", "c", "a")), "the joints form a cycle"),
    "link with two parents": (urdf_text(link("a") + link("b") + link("c"),
                                        joint("j1", "a", "b") + joint("j2", "c", "b")),
                              "is the child of two joints"),
    "missing child link": (urdf_text(link("a") + link("b"), joint("j1", "a", "b") + joint("j2", "b", "zz")),
                           "its child link 'zz' is not in the URDF"),
    "inertial without inertia": (two_links('<inertial><mass value="1"/></inertial>'), "has no <inertia"),
    "negative box size": (two_links(geometry='<box size="-1 1 1"/>'), "<box>: expected 3 sizes"),
    "two-value box size": (two_links(geometry='<box size="1 1"/>'), "<box>: expected 3 sizes"),
    "empty mesh": (two_links(geometry=mesh("empty.stl")), "the file is empty"),
    "mesh without filename": (two_links(geometry="<mesh/>"), "<mesh>: has no filename"),
    "negative mass": (two_links('<inertial><mass value="-1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" '
                                'iyz="0" izz="0.1"/></inertial>'), "'link[b].inertial.mass': expected a number >= 0"),
    "negative inertia": (two_links('<inertial><mass value="1"/><inertia ixx="-0.1" ixy="0" ixz="0" iyy="0.1" '
                                   'iyz="0" izz="0.1"/></inertial>'), "positive semi-definite"),
    "mesh path ../": (two_links(geometry=mesh("../outside.stl")), "leaves its package folder"),
    "mesh path package://x/../..": (two_links(geometry=mesh("package://x/../outside.stl")),
                                    "leaves its package folder"),
    "absolute mesh path": (two_links(geometry=mesh("/etc/hostname")), "an absolute path or URL is not followed"),
    "4 GiB mesh": (two_links(geometry=mesh("huge.stl")), "more than the"),
    "header claiming 2^32-1 triangles": (two_links(geometry=mesh("claims.stl")), "header claims 4294967295"),
    "robot name of 1 MB": (urdf_text(link("a") + link("b"), joint("j1", "a", "b"), name="r" * 2 ** 20),
                           "at most 64 characters"),
    "joint axis overflowing": (two_links().replace('axis xyz="0 0 1"', 'axis xyz="1e308 1e308 0"'),
                               "joint 'j1' <axis xyz>"),
}


@pytest.mark.parametrize("case", URDF_CASES)
@pytest.mark.usefixtures("urdf_reader")
def test_bad_urdf_is_refused_through_the_cli(case, tmp_path, capsys):
    text, fragment = URDF_CASES[case]
    package = tmp_path / "x"
    (package / "urdf").mkdir(parents=True)
    (tmp_path / "outside.stl").write_bytes(binary_stl(1))
    (package / "urdf" / "empty.stl").write_bytes(b"")
    (package / "urdf" / "claims.stl").write_bytes(binary_stl(1, claimed=2 ** 32 - 1))
    with open(package / "urdf" / "huge.stl", "wb") as f:
        f.truncate(4 * 2 ** 30)                            # sparse: no disk used
    path = package / "urdf" / "r.urdf"
    path.write_text(text)
    out = tmp_path / "out"
    refused(["generate", str(path), "--out", str(out)], capsys, out, fragment)


@pytest.mark.usefixtures("urdf_reader")
def test_sidecar_name_too_long_is_refused(tmp_path, capsys):
    urdf = tmp_path / "r.urdf"
    urdf.write_text(two_links())
    hydro = tmp_path / "hydro.toml"
    hydro.write_text(f'name = "{"n" * 100}"\n')
    out = tmp_path / "out"
    refused(["generate", str(urdf), "--hydro", str(hydro), "--out", str(out)], capsys, out, "'name'")


@pytest.mark.usefixtures("urdf_reader")
def test_good_mesh_inside_the_package_still_loads(tmp_path, capsys):
    """The refusals above are not a blanket refusal: a small binary STL beside the URDF is read."""
    (tmp_path / "ok.stl").write_bytes(binary_stl(4))
    urdf = tmp_path / "r.urdf"
    urdf.write_text(two_links(geometry=mesh("ok.stl")))
    code = main(["generate", str(urdf), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 0, err


# -- trajectory ------------------------------------------------------------------------------

TRAJECTORY_CASES = {
    "last waypoint at 1e5 s": ('kind = "joint"\nwaypoints = [[0.0, 0, 0, 0], [100000.0, 0.1, 0.1, 0.1]]\n',
                               "more than 1000000"),
    "q = 1e308": ('kind = "joint"\nwaypoints = [[0.0, 0, 0, 0], [1.0, 1e308, 0.1, 0.1]]\n',
                  "'waypoints[1]': 1e+308 is not a finite number"),
}


@pytest.mark.parametrize("case", TRAJECTORY_CASES)
def test_bad_trajectory_is_refused_before_anything_is_built(case, tmp_path, capsys, monkeypatch):
    import codegen.simulation.harness as harness

    def no_build(*args, **kwargs):
        raise AssertionError("the harness was built for a trajectory the loader should refuse")
    monkeypatch.setattr(harness, "build_harness", no_build)
    text, fragment = TRAJECTORY_CASES[case]
    path = tmp_path / "t.toml"
    path.write_text(text)
    out = tmp_path / "out"
    refused(["run", "--trajectory", str(path), "--out", str(out)], capsys, out, fragment)


def test_replay_with_a_trajectory_is_refused_not_ignored(tmp_path, capsys):
    """A replayed run follows its campaign's trajectory: a --trajectory beside --replay is a conflict."""
    out = tmp_path / "out"
    refused(["run", "--replay", str(tmp_path / "campaign.parquet"), "--index", "0", "--trajectory",
             str(REPO / "examples" / "trajectories" / "puma3_line.toml"), "--out", str(out)], capsys, out,
            "--replay and --trajectory: give one")


def test_scenario_too_long_for_a_table_is_refused_before_anything_is_built(tmp_path, capsys, monkeypatch):
    import codegen.simulation.harness as harness
    monkeypatch.setattr(harness, "build_harness", lambda *a, **k: pytest.fail("the harness was built"))
    path = arm_file(tmp_path, lambda d: d.setdefault("scenario", {}).update(duration=1e5))
    out = tmp_path / "out"
    refused(["run", str(path), "--out", str(out)], capsys, out, "more than 1000000")


DEEP = "x = " + "[" * 100000 + "]" * 100000 + "\n"     # tomllib's recursion: RecursionError before


@pytest.mark.usefixtures("urdf_reader")
def test_toml_nested_too_deeply_is_a_message_in_every_toml_loader(tmp_path, capsys):
    deep = tmp_path / "deep.toml"
    deep.write_text(DEEP)
    urdf = tmp_path / "r.urdf"
    urdf.write_text(two_links())
    out = tmp_path / "out"
    refused(["generate", str(deep), "--out", str(out)], capsys, out, "nested too deeply")
    refused(["generate", str(urdf), "--hydro", str(deep), "--out", str(out)], capsys, out, "nested too deeply")
    refused(["run", "--trajectory", str(deep), "--out", str(out)], capsys, out, "nested too deeply")


@pytest.mark.usefixtures("urdf_reader")
def test_mesh_that_is_a_fifo_is_refused_without_blocking(tmp_path, capsys):
    import os
    os.mkfifo(tmp_path / "fifo.stl")
    urdf = tmp_path / "r.urdf"
    urdf.write_text(two_links(geometry=mesh("fifo.stl")))
    out = tmp_path / "out"
    refused(["generate", str(urdf), "--out", str(out)], capsys, out, "not a regular file")


@pytest.mark.usefixtures("urdf_reader")
def test_long_link_name_is_named_once_not_repeated_in_every_message(tmp_path, capsys):
    """The long fuzz run's one URDF finding: a 5000-character link name was repeated in the next message."""
    urdf = tmp_path / "r.urdf"
    urdf.write_text(two_links('<inertial><mass value="-1"/></inertial>').replace('"b"', '"' + "x" * 5000 + '"'))
    out = tmp_path / "out"
    err = refused(["generate", str(urdf), "--out", str(out)], capsys, out, "a link name of 5000 characters")
    assert max(len(line) for line in err.splitlines()) < 500, err
