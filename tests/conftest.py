"""Test tiers and the CI rule on skips.

Two markers (declared in pyproject.toml) split the suite:

- ``slow``: the test builds the C harness or anything with CMake, runs the main job, a campaign, a
  fuzzer, the wheel or the benchmark, compiles every generated function, or takes more than about
  2 s on its own (``--durations`` of the full suite tells). The rule for a new test: **any test that
  builds the harness (``build_harness``, ``python -m codegen run``, ``cmake``) is slow.**
- ``tools``: the test needs a tool beyond the host C compiler (qemu, the ARM cross compiler,
  matiec, cppcheck, clang/libFuzzer, valgrind).

``python3 -m pytest`` runs neither (pyproject's ``addopts``); ``bash .ci/run`` runs everything
(``-m ""``). Markers are assigned here, by file or by test, so that test files stay free of tier
bookkeeping: add a row for a new slow or tool-bound test.

Scheduling on xdist workers (``.ci/run``: ``-n 2 --dist loadgroup --no-loadscope-reorder``): a file's
tests are one unit, run on one worker in file order (they share module fixtures and build folders),
except the long tests of ALONE, each a unit of its own (they share nothing with their file's other
tests). Units are handed out longest first (ALONE's seconds, about a file's measured share else),
so that no long test starts last and the two workers finish together.

In CI (``CI`` set), a skip whose reason names a tool or package that ``.ci/run`` installs
(``CI_PROVIDES``) is turned into a failure: CI must run every test. That holds for a skip inside a
test or its fixtures and for one that skips a whole file at collection (a module-level
``pytest.importorskip("pinocchio")``): the file's collection then fails.
"""
import os
import shutil
import tempfile

import pytest

SLOW, TOOLS = "slow", "tools"

# file -> markers of all its tests; "file::test" (a test's name) overrides its file, and
# "file::test[params]" (one parametrisation) overrides both
TIERS = {
    "test_arm_file.py::test_cli_generates_for_another_arm": (SLOW,),
    "test_bad_inputs.py::test_bad_arm_file_is_refused_through_the_cli[products overflow float]": (SLOW,),
    "test_bench.py": (SLOW,),
    "test_drives.py::test_observer_tracks_injected_disturbance": (SLOW,),
    "test_drives.py::test_printed_observer_signs_diverge": (SLOW,),
    "test_drives.py::test_sacd_with_paper_inductance_departs_only_by_the_dropped_term": (SLOW,),
    "test_campaign.py": (SLOW,),
    "test_campaign_inputs.py": (SLOW,),
    "test_check.py": (SLOW,),
    "test_check.py::test_the_header_records_what_generated_it": (),
    "test_check.py::test_stale_names_the_file_and_the_first_differing_line": (),
    "test_check.py::test_a_record_that_differs_says_what_changed": (),
    "test_check.py::test_an_expected_option_the_folder_lacks_fails_as_options": (),
    "test_check.py::test_bad_usage_exits_2_with_one_line": (),
    "test_check.py::test_record_line_is_inside_the_first_comment": (),
    "test_check.py::test_full_level_passes_on_the_built_in_arm": (SLOW, TOOLS),
    "test_check.py::test_an_m4f_budget_exceeded_fails_naming_it": (SLOW, TOOLS),
    "test_check.py::test_an_st_folder_is_compared_through_matiec": (SLOW, TOOLS),
    "test_ci_templates.py": (SLOW,),
    "test_ci_templates.py::test_the_templates_pin_this_version": (),
    "test_ci_templates.py::test_the_readme_shows_the_ci_step": (),
    "test_closed_loop.py": (SLOW,),
    "test_embedded.py": (SLOW, TOOLS),
    "test_embedded.py::test_float_object_code_has_no_double": (TOOLS,),
    "test_embedded.py::test_double_object_code_does_use_soft_double": (TOOLS,),
    "test_embedded.py::test_host_float_closed_loop_keeps_paper_ordering": (SLOW,),
    "test_emitter_fuzz.py": (SLOW,),
    "test_emitter_fuzz.py::test_st_emitter_equals_c_bit_for_bit": (SLOW, TOOLS),
    "test_emitter_fuzz.py::test_st_literal_outside_matiec_range_is_an_exact_product": (),
    "test_emitter_fuzz.py::test_fmax_fmin_ties_and_nan_as_casadi": (),
    "test_export.py::test_cmake_builds_generated_library": (SLOW,),
    "test_export.py::test_generated_c_equals_casadi_bit_for_bit": (SLOW,),
    "test_export.py::test_generated_c_equals_casadis_own_code_generator": (SLOW,),
    "test_export.py::test_casadi_calling_convention_reads_null_inputs_as_zero_and_skips_null_outputs": (SLOW,),
    "test_extras.py::test_run_without_the_plots_extra_writes_everything_but_the_figure": (SLOW,),
    "test_faults.py": (SLOW,),
    "test_faults.py::test_bounds_are_judged_at_a_stated_nominal_and_scale_with_the_measured_one_only_without": (),
    "test_fmu.py": (SLOW,),
    "test_identification.py": (SLOW,),
    "test_rls.py": (SLOW,),
    "test_rls.py::test_rls_converges_to_the_true_theta_on_noise_free_data": (),
    "test_rls.py::test_adapt_state_layout": (),
    "test_vehicle.py": (SLOW,),
    "test_hang_c.py": (SLOW,),
    "test_hang_c.py::test_hang_mode_refuses_an_arm_without_vehicle": (),
    "test_hang_c.py::test_vehicle_functions_only_with_a_vehicle": (),
    "test_base_wrench.py": (SLOW,),
    "test_fluid.py::test_total_drag_independent_of_slices_for_large_n": (SLOW,),
    "test_harness_inputs.py": (SLOW,),
    "test_header.py::test_example_firmware_loop_builds_and_runs": (SLOW,),
    "test_header.py::test_every_function_callable_from_header_macros_and_alias_safe": (SLOW,),
    "test_loader_fuzz.py": (SLOW,),
    "test_new_arm.py::test_derived_settings_make_the_observers_help_the_extended_law_on_the_ur10": (SLOW,),
    "test_new_arm.py::test_derived_settings_make_the_observers_help_the_extended_law_on_the_panda": (SLOW,),
    "test_new_arm.py::test_the_puma_settings_on_the_ur10_warn_of_the_observer_bound": (SLOW,),
    "test_new_arm.py::test_limits_appear_in_the_header_only_when_given": (SLOW,),
    "test_p_star_table.py": (SLOW,),
    "test_package.py": (SLOW,),
    "test_parameters.py::test_closed_loop_c_equals_python_with_runtime_parameters": (SLOW,),
    "test_parameters.py::test_generated_c_with_p_equals_casadi_bit_for_bit": (SLOW,),
    "test_parameters.py::test_functions_at_nominal_p_equal_the_baked_ones": (SLOW,),
    "test_parameters.py::test_scaled_p_equals_the_baked_arm_file_with_those_values": (SLOW,),
    "test_parameters.py::test_controller_settings_as_runtime_entries_equal_the_baked_controller": (SLOW,),
    "test_parameters.py::test_campaign_library_reads_p_at_the_offsets_python_writes": (SLOW,),
    "test_plant.py::test_default_integrator_within_tolerance_of_fine_rk4": (SLOW,),
    "test_plc.py": (SLOW, TOOLS),
    "test_pool.py": (SLOW,),
    "test_pool.py::test_copied_trials_are_the_recorded_files": (),
    "test_pool.py::test_fixed_bodies_are_point_masses_and_buoyancies_in_the_vehicle": (),
    "test_pool.py::test_recorded_logs_map_columns_offsets_and_signs": (),
    "test_pool.py::test_bad_rig_sidecar_is_refused_by_name": (),
    "test_pool.py::test_heave_drift_gives_the_buoyancy_of_the_steady_speed": (),
    "test_reliability.py::test_fuzz_generated_code": (SLOW, TOOLS),
    "test_reliability.py::test_fuzz_harness_readers": (SLOW, TOOLS),
    "test_reliability.py::test_a_fuzz_run_is_repeated_input_for_input": (SLOW, TOOLS),
    "test_reliability.py::test_sanitized_harness_runs_default_scenario_clean": (SLOW,),
    "test_reliability.py::test_harness_under_valgrind": (SLOW, TOOLS),
    "test_reliability.py::test_generating_twice_is_byte_identical": (SLOW,),
    "test_trajectory_file.py::test_main_job_on_a_four_joint_prismatic_arm_in_water": (SLOW,),
    "test_tune.py::test_a_small_study_writes_its_outputs_starts_from_the_baseline_and_resumes": (SLOW,),
    "test_tune.py::test_a_pruned_study_reaches_the_unpruned_objective_within_its_tolerance": (SLOW,),
    "test_build.py::test_the_cache_compiles_a_function_once_and_again_only_when_it_changes": (SLOW,),
    "test_build.py::test_the_harness_it_links_runs_as_the_cmake_build": (SLOW,),
    "test_urdf.py::test_underwater_urdf_arm_derives_cylinders_generates_and_equals_casadi": (SLOW,),
    "test_urdf.py::test_generate_writes_the_derived_cylinders_next_to_the_code": (SLOW,),
    "test_urdf.py::test_structurally_sparse_mass_matrix_is_exported_dense": (SLOW,),
    "test_features.py": (SLOW,),
    "test_zoo.py": (SLOW,),
    "test_urdf_chain.py::test_tiagos_arm_generates_and_runs_c_equal_python": (SLOW,),
    "test_settings_rules.py::test_runtime_fluid_and_drive_without_a_controller_section_generate": (SLOW,),
    "test_settings_rules.py::test_a_heavier_arm_gets_stiffer_gains_and_a_slower_filter": (SLOW,),
    "test_settings_rules.py::test_the_papers_settings_on_the_puma_fail_the_observer_loop_the_rules_pass_it": (SLOW,),
}

# Long tests that share no fixture or folder with the rest of their file: test -> seconds (2-core CI
# run, to order the units); a key is "file::test" or "file::test[params]", as in TIERS
ALONE = {
    "test_embedded.py::test_report_static_analysis": 330,
    "test_check.py::test_full_level_passes_on_the_built_in_arm": 60,
    "test_embedded.py::test_report_function_costs": 180,
    "test_embedded.py::test_report_firmware": 40,
    "test_embedded.py::test_report_plc": 40,
    "test_embedded.py::test_emulated_m4f_controller_matches_host_double": 40,
    "test_embedded.py::test_host_float_closed_loop_keeps_paper_ordering": 40,
    "test_embedded.py::test_double_object_code_does_use_soft_double": 65,
    "test_embedded.py::test_float_object_code_has_no_double": 45,
    "test_bench.py::test_bench_quick": 249,
    "test_fmu.py::test_urdf_arm_fmus_validate": 190,
    "test_plc.py::test_every_block_matches_the_c[cartesian4_p-double]": 60,
    "test_plc.py::test_every_block_matches_the_c[six-double]": 50,
    "test_plc.py::test_every_block_matches_the_c[cartesian4-double]": 30,
    "test_plc.py::test_every_block_matches_the_c[puma3-double]": 20,
    "test_plc.py::test_every_block_matches_the_c[puma3-float]": 20,
    "test_plc.py::test_closed_loop_with_the_st_controller_reproduces_the_c_run": 61,
    "test_parameters.py::test_generated_c_with_p_equals_casadi_bit_for_bit": 63,
    "test_tune.py::test_a_small_study_writes_its_outputs_starts_from_the_baseline_and_resumes": 60,
    "test_tune.py::test_a_pruned_study_reaches_the_unpruned_objective_within_its_tolerance": 90,
    "test_trajectory_file.py::test_main_job_on_a_four_joint_prismatic_arm_in_water": 57,
    "test_extras.py::test_run_without_the_plots_extra_writes_everything_but_the_figure": 41,
    "test_features.py::test_every_combination_generates_compiles_and_runs_c_equal_python_or_is_refused_by_field": 60,
    "test_urdf_chain.py::test_tiagos_arm_generates_and_runs_c_equal_python": 60,
}
# a file's unit, the seconds of its tests not in ALONE (estimates from --durations of the full suite: only
# the order of the units depends on them), else FILE_DEFAULT_S per test
FILE_SECONDS = {"test_campaign.py": 250, "test_check.py": 150, "test_ci_templates.py": 200, "test_parameters.py": 200, "test_fmu.py": 120, "test_reliability.py": 120,
                "test_faults.py": 90, "test_closed_loop.py": 80, "test_campaign_inputs.py": 80, "test_export.py": 80,
                "test_vehicle.py": 60, "test_identification.py": 60, "test_urdf.py": 60, "test_new_arm.py": 60,
                "test_emitter_fuzz.py": 60, "test_package.py": 60, "test_rls.py": 50, "test_header.py": 40,
                "test_harness_inputs.py": 40, "test_loader_fuzz.py": 30, "test_p_star_table.py": 30,
                "test_base_wrench.py": 30, "test_drives.py": 30, "test_pool.py": 120, "test_hang_c.py": 100, "test_hang_plan.py": 15,
                "test_zoo.py": 50, "test_settings_rules.py": 20}
FILE_DEFAULT_S = 0.5

# What .ci/run installs (Debian packages, the test extra, matiec): the one list of what CI must have.
# A skip whose reason names one of these fails in CI.
CI_PROVIDES = ("cmake", "ctest", "gcc", "g++", "arm-none-eabi-gcc", "arm-none-eabi-nm", "arm-none-eabi-objdump",
               "qemu-system-arm", "cppcheck", "clang", "valgrind", "matiec", "iec2c", "PLCopen",
               "pinocchio", "yourdfpy", "lxml", "blark", "example-robot-data", "example_robot_data", "fmpy", "toppra",
               "junitparser", "yaml", "hypothesis")


# The arms on which the claims made for every generated file (only <math.h>, no malloc, no mutable
# static, header macros that size every call and alias-safe outputs, no double in float code) are
# checked (tests/test_export.py, test_header.py, test_embedded.py): the committed puma3 folders and,
# generated once per session, an arm with runtime parameters (every coefficient and setting in p), one
# with a vehicle (hang mode) and a URDF chain. The generated ones are slow.
CLAIM_ARMS = ("puma3", "runtime_p", "vehicle", "urdf")
CLAIM_CASES = [(arm, precision) for arm in CLAIM_ARMS for precision in ("double", "float")]
for _arm, _precision in (c for c in CLAIM_CASES if c[0] != "puma3"):
    for _test in ("test_export.py::test_generated_code_uses_only_math_h", "test_export.py::test_no_static_mutable_state"):
        TIERS[f"{_test}[{_arm}-{_precision}]"] = (SLOW,)


def _claim_setup(arm: str, folder):
    """The Setup of a CLAIM_ARMS arm (its files written to ``folder`` where it needs some)."""
    from codegen.description.load import load_setup
    from codegen.description.reader import setup_from_dict
    from arms import prismatic_dict
    from tools import REPO
    if arm == "runtime_p":
        d = {**prismatic_dict(), "parameters": {"runtime": ["fluid", "drive", "density", "controller"]}}
        return setup_from_dict(d, "cartesian4_p")
    if arm == "vehicle":
        return load_setup(REPO / "examples" / "vehicles" / "puma3_hang.toml")
    pytest.importorskip("yourdfpy")
    (folder / "water.toml").write_text('[fluid]\nmedium = "water"\n')
    return load_setup(REPO / "examples" / "vehicles" / "alpha5.urdf", folder / "water.toml")


@pytest.fixture(scope="session")
def generated_arms(tmp_path_factory):
    """(arm of CLAIM_ARMS, precision) -> (setup, folder of its generated C): puma3's committed folders
    (a test keeps them fresh), the others generated here once per session."""
    import codegen
    from codegen.commands.generate import generate
    from tools import REPO
    made = {}

    def get(arm: str, precision: str):
        if arm == "puma3":
            return codegen.default_setup(), REPO / "generated" / ("puma3" if precision == "double" else "puma3_float")
        if (arm, precision) not in made:
            folder = tmp_path_factory.mktemp(f"{arm}_{precision}")
            setup = _claim_setup(arm, folder)
            generate(setup, folder / "out", precision)
            made[arm, precision] = setup, folder / "out"
        return made[arm, precision]
    return get


def _keys(nodeid: str) -> tuple:
    """The table keys of a test, most specific first: its parametrisation, its name, its file."""
    path, _, name = nodeid.partition("::")
    file = path.rsplit("/", 1)[-1]
    return f"{file}::{name}", f"{file}::{name.split('[', 1)[0]}", file


def tiers_of(nodeid: str) -> tuple:
    """The markers of a test from TIERS: its parametrisation's row, else its own, else its file's."""
    return next((TIERS[key] for key in _keys(nodeid) if key in TIERS), ())


NO_BRACKETS = str.maketrans("[]", "()")


def unit_of(nodeid: str) -> tuple[str, float | None]:
    """The xdist group of a test and, for a test of ALONE, its seconds (None: a test of its file's unit)."""
    alone = next((key for key in _keys(nodeid)[:2] if key in ALONE), None)
    # xdist reads "nodeid@group" and takes a group ending in "]" for a parametrisation's id: no brackets
    return (nodeid.translate(NO_BRACKETS), ALONE[alone]) if alone else (_keys(nodeid)[2], None)


_CCACHE_OWNER = []     # the cache folder, in the process that made it (xdist's controller or a plain run)


def pytest_configure(config):
    """One ccache for the session's CMake builds (the harness for the same model is built by many
    tests and commands): keyed by the compiler, its flags and the preprocessed source, so a hit is
    the object file the compiler would write. xdist's workers inherit it. Off without ccache or when
    the caller chose a launcher."""
    if os.environ.get("CMAKE_C_COMPILER_LAUNCHER") or os.environ.get("CCACHE_DIR") or not shutil.which("ccache"):
        return
    folder = tempfile.mkdtemp(prefix="uw-ccache-")
    _CCACHE_OWNER.append(folder)
    os.environ.update(CMAKE_C_COMPILER_LAUNCHER="ccache", CMAKE_CXX_COMPILER_LAUNCHER="ccache", CCACHE_DIR=folder,
                      CCACHE_BASEDIR=tempfile.gettempdir())   # sources in tmp folders: hashed by relative path


def pytest_unconfigure(config):
    for folder in _CCACHE_OWNER:
        shutil.rmtree(folder, ignore_errors=True)


def pytest_collection_modifyitems(config, items):
    seconds = {}
    for item in items:
        for marker in tiers_of(item.nodeid):
            item.add_marker(getattr(pytest.mark, marker))
        group, alone = unit_of(item.nodeid)
        item.add_marker(pytest.mark.xdist_group(group))
        seconds[group] = alone if alone is not None else FILE_SECONDS.get(group, seconds.get(group, 0) + FILE_DEFAULT_S)
    # longest unit first; a file's tests stay together and in order (sorted() is stable)
    items[:] = sorted(items, key=lambda item: -seconds[unit_of(item.nodeid)[0]])


def ci_must_run(reason: str) -> bool:
    return bool(os.environ.get("CI")) and any(tool in reason for tool in CI_PROVIDES)


def _fail_a_ci_skip(report, what: str) -> None:
    """A skipped test or collection report whose reason CI provides becomes a failure."""
    if report.skipped and isinstance(report.longrepr, tuple):
        reason = str(report.longrepr[2])
        if ci_must_run(reason):
            report.outcome = "failed"
            report.longrepr = f"CI must run {what} (.ci/run installs what it needs), but it skipped: {reason}"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    _fail_a_ci_skip(outcome.get_result(), "this test")


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    """A file skipped whole at collection never reaches pytest_runtest_makereport."""
    outcome = yield
    _fail_a_ci_skip(outcome.get_result(), f"the tests of {collector.nodeid}")
