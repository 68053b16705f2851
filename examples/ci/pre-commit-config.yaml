# .pre-commit-config.yaml of a firmware repository: `uwcodegen check --level quick` before each commit that
# touches the arm file or the generated folder (stale and numerics; about as long as one compile of the folder).
# The hook is defined in uwcodegen's .pre-commit-hooks.yaml (id uwcodegen-check); pre-commit installs
# uwcodegen from the repository and revision given here.
repos:
  - repo: https://example.org/uwcodegen.git   # uwcodegen's repository
    rev: v0.3.0                               # the version that generated the folder
    hooks:
      - id: uwcodegen-check
        args: [arm/my_arm.toml, --generated, firmware/generated/my_arm]
        files: ^(arm/my_arm\.toml|firmware/generated/my_arm/)
