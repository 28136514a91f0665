"""Configuration: the typed, frozen case models (models.py; pydantic, strict) and the TOML case files with
their recipes and --set overrides (case_files.py)."""
