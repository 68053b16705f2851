# pre-commit hooks of uwcodegen (https://pre-commit.com): examples/ci/pre-commit-config.yaml shows a
# firmware repository's configuration. Give the arm file and the generated folder as args.
- id: uwcodegen-check
  name: uwcodegen check
  description: the generated folder is what the arm file generates, and its C computes what the model does
  entry: uwcodegen check
  language: python
  pass_filenames: false
  args: []
