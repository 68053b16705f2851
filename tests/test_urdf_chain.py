"""A URDF judged by its chain (issue 30): defects in links and joints the arm does not use (a sensor on
the base, another branch of the tree) are one warning; the same defects in the chain's links, or in a
link fixed to one of them (it moves with the arm: its mass is merged), stay errors. TIAGo's arm, whose
base carries two antennas with non-PSD inertias, generates and runs with C = Python bit for bit."""
import importlib.metadata
import warnings

import pytest

import codegen
from codegen.description.load import load_setup

pytest.importorskip("yourdfpy")

GOOD = '<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>'
NOT_PSD = ('<inertial><mass value="1"/><inertia ixx="-0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>'
           '</inertial>')
BAD_BOX = '<collision><geometry><box size="-1 1 1"/></geometry></collision>'


def link(name, body=GOOD):
    return f'<link name="{name}">{body}</link>'


def joint(name, parent, child, kind="revolute", origin="0 0 0.2"):
    limit = '<limit lower="-2" upper="2" effort="10" velocity="2"/>' if kind != "fixed" else ""
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{origin}"/><axis xyz="0 1 0"/>{limit}</joint>')


def urdf(tmp_path, links: str, joints: str):
    path = tmp_path / "r.urdf"
    path.write_text(f'<?xml version="1.0"?><robot name="r">{links}{joints}</robot>')
    return path


def arm(extra_links="", extra_joints="", body1=GOOD):
    """base -> l0 -> l1 (the chain), plus what a case adds."""
    return (link("base") + link("l0") + link("l1", body1) + extra_links,
            joint("j0", "base", "l0") + joint("j1", "l0", "l1") + extra_joints)


def sidecar(tmp_path, text='[fluid]\nmedium = "none"\n'):
    path = tmp_path / "hydro.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("body", [NOT_PSD, BAD_BOX], ids=["inertia not PSD", "negative box"])
def test_a_defect_on_a_sensor_fixed_to_the_base_is_one_warning(body, tmp_path):
    path = urdf(tmp_path, *arm(link("antenna", body), joint("antenna_joint", "base", "antenna", "fixed")))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        setup = load_setup(path, sidecar(tmp_path))
    assert setup.arm.n == 2
    messages = [str(w.message) for w in caught]
    assert len(messages) == 1 and "outside the chain 'base' -> 'l1'" in messages[0] and "antenna" in messages[0], messages


def test_a_defect_on_another_branch_warns_and_is_an_error_when_that_branch_is_the_chain(tmp_path):
    links, joints = arm(link("m0") + link("m1", NOT_PSD), joint("k0", "base", "m0") + joint("k1", "m0", "m1"))
    path = urdf(tmp_path, links, joints)
    with pytest.warns(UserWarning, match=r"outside the chain 'base' -> 'l1'.*link\[m1\]"):
        assert load_setup(path, sidecar(tmp_path, '[fluid]\nmedium = "none"\n[chain]\ntip = "l1"\n')).arm.n == 2
    with pytest.raises(codegen.ArmFileError, match=r"link\[m1\]\.inertial\.inertia.*positive semi-definite"):
        load_setup(path, sidecar(tmp_path, '[fluid]\nmedium = "none"\n[chain]\ntip = "m1"\n'))


@pytest.mark.parametrize("body", [NOT_PSD, BAD_BOX], ids=["inertia not PSD", "negative box"])
def test_a_defect_on_a_link_fixed_to_the_chain_stays_an_error(body, tmp_path):
    """A camera fixed to l1 moves with the arm: its mass is merged into l1, its shape into l1's cylinder."""
    path = urdf(tmp_path, *arm(link("camera", body), joint("camera_joint", "l1", "camera", "fixed")))
    with pytest.raises(codegen.ArmFileError, match="camera"):
        load_setup(path, sidecar(tmp_path))


def test_a_defect_on_a_chain_link_stays_an_error(tmp_path):
    with pytest.raises(codegen.ArmFileError, match=r"link\[l1\]\.inertial\.inertia"):
        load_setup(urdf(tmp_path, *arm(body1=NOT_PSD)), sidecar(tmp_path))


def test_a_bad_origin_outside_the_chain_warns_and_on_the_way_to_the_chain_is_an_error(tmp_path):
    links, joints = arm(link("mast") + link("antenna"), joint("mast_joint", "base", "mast", "fixed")
                        + joint("antenna_joint", "mast", "antenna", "fixed", origin="0 0 1e300"))
    with pytest.warns(UserWarning, match="antenna_joint"):
        load_setup(urdf(tmp_path, links, joints), sidecar(tmp_path))
    # the chain starts at 'mast''s child through a joint with the bad origin: that origin places the arm
    links = link("base") + link("mast") + link("l0") + link("l1")
    joints = (joint("mast_joint", "base", "mast", "fixed", origin="0 0 1e300") + joint("j0", "mast", "l0")
              + joint("j1", "l0", "l1"))
    with pytest.raises(codegen.ArmFileError, match="mast_joint"):
        load_setup(urdf(tmp_path, links, joints), sidecar(tmp_path))


TIAGO = "tiago_description/robots/tiago_no_hand.urdf"
TIAGO_SIDECAR = ('name = "tiago_arm"\n[fluid]\nmedium = "water"\n[chain]\nbase = "torso_lift_link"\n'
                 'tip = "arm_7_link"\n')


def tiago():
    files = [f for f in importlib.metadata.files("example-robot-data") or [] if str(f).endswith(TIAGO)]
    if not files:
        pytest.skip(f"example-robot-data does not ship {TIAGO}")
    return files[0].locate()


def test_tiagos_arm_loads_with_one_warning_for_its_antennas(tmp_path):
    with pytest.warns(UserWarning, match=r"2 defects in links or joints outside the chain.*base_antenna"):
        setup = load_setup(tiago(), sidecar(tmp_path, TIAGO_SIDECAR))
    assert setup.arm.n == 7 and setup.link_names[-1] == "arm_7_link"


def test_tiagos_arm_generates_and_runs_c_equal_python(tmp_path):
    """generate for TIAGo's arm, then a short run (0.5 s, inside its limits) in C and in Python."""
    from feature_cases import _Clock, cli, compile_strictly, short_run
    from tools import require_tools
    require_tools("gcc", "cmake")
    hydro = sidecar(tmp_path, TIAGO_SIDECAR)
    move = tmp_path / "move.toml"
    move.write_text('kind = "joint"\nwaypoints = [[0.0, 0.2, 0.0, -1.0, 1.0, 0.5, 0.0, 0.0],\n'
                    '             [0.5, 0.3, 0.1, -0.9, 1.1, 0.6, 0.1, 0.1]]\n')
    args = [str(tiago()), "--hydro", str(hydro)]
    code, _, err = cli(["generate", *args, "--out", str(tmp_path / "gen")])
    assert code == 0, err
    assert "outside the chain" in err and "error" not in err, err
    compile_strictly(tmp_path / "gen", "double")
    short_run("tiago_arm", args, move, tmp_path / "gen", tmp_path, ("pid", "extended_observer"), _Clock())
