"""Description: arm files (TOML) -> frozen, validated values. Knows files and units, nothing of CasADi.

``reader`` (the file reader), ``schema`` (field-by-field TOML access with clear errors), ``model`` (the
arm's dataclasses), ``settings`` (controller and scenario, kept next to the arm), ``dh`` (conventions)."""
