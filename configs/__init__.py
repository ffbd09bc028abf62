"""The presets shipped with jaxphase: `configs/<env>/<preset>.yaml`, one folder per env name.

A package only so that the wheel installs the YAML files (pyproject's package-data); nothing imports it.
`jaxphase.load_config("pyflags/ppo_cpu.yaml")` (or `configs/pyflags/ppo_cpu.yaml`) finds a preset here when no
such file exists where it is run (`jaxphase.config.resolve_config_path`).
"""
