# uwcodegen check in a firmware repository (GitHub Actions): copy to .github/workflows/uwcodegen.yml and
# set the three paths. The job fails when the committed generated folder is not what the arm file
# generates (stale: a changed arm file, a hand edit, a missing file, another uwcodegen or CasADi), when
# its C does not compute what the model does, or when the closed loop in C departs from the Python one.
# check.xml (JUnit) and check.json are kept as artifacts; `uwcodegen check --help` lists the options
# (e.g. --flash-budget / --stack-budget with the ARM cross compiler installed).
name: uwcodegen check
on: [push, pull_request]
jobs:
  uwcodegen-check:
    runs-on: ubuntu-latest            # has gcc and CMake
    env:
      ARM: arm/my_arm.toml                  # the arm file the folder was generated from
      GENERATED: firmware/generated/my_arm  # the committed folder (python -m codegen generate ... --out it)
      TRAJECTORY: arm/my_arm_move.toml      # the path the closed-loop check follows
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.12"
      # the uwcodegen that generated the folder (its header's uwcodegen-record line names it and CasADi's)
      - run: python -m pip install "uwcodegen==0.3.0"
      - run: python -m codegen check "$ARM" --generated "$GENERATED" --level full --trajectory "$TRAJECTORY" --junit check.xml --json check.json
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: uwcodegen-check
          path: check.*
