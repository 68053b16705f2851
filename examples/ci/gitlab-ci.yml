# uwcodegen check as a GitLab CI job: add it to the repository's .gitlab-ci.yml and set the three paths.
# The job fails when the committed generated folder is stale, when its C does not compute what the model
# does, or when the closed loop in C departs from the Python one; GitLab shows check.xml as test results.
uwcodegen-check:
  image: python:3.12                  # has gcc; CMake is installed below where it is missing
  variables:
    ARM: arm/my_arm.toml                  # the arm file the folder was generated from
    GENERATED: firmware/generated/my_arm  # the committed folder (python -m codegen generate ... --out it)
    TRAJECTORY: arm/my_arm_move.toml      # the path the closed-loop check follows
  before_script:
    - command -v cmake >/dev/null || (apt-get update -qq && apt-get install -y -qq cmake)
    # the uwcodegen that generated the folder (its header's uwcodegen-record line names it and CasADi's)
    - python -m pip install "uwcodegen==0.3.0"
  script:
    - python -m codegen check "$ARM" --generated "$GENERATED" --level full --trajectory "$TRAJECTORY" --junit check.xml --json check.json
  artifacts:
    when: always
    paths: [check.json, check.xml]
    reports:
      junit: check.xml
