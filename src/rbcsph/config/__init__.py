"""Configuration: the typed, frozen case models (models.py, the solver's in solver_models.py, their base in
base.py; pydantic, strict), the recipes (recipes.py), and the TOML case files (case_files.py), with their
``--set`` overrides (overrides.py, keypaths.py), one-line messages (messages.py), the checks of a whole case
(checks.py) and the generated case-file reference (reference.py)."""
