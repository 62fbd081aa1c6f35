"""Load a calibration config from TOML into validated, frozen dataclasses.

The schema lives in the section dataclasses themselves: every TOML key is a field whose
metadata holds its check (yadecal.schema), so names, defaults, checks and error messages
cannot drift apart. Validation stops at the first mistake and reports it as one line naming
file, key and fix.

This module is the package's face: parse_config and load_config, and every name other code
imports from yadecal.config. The package, by concern:

- scene_sections: the sections of the simulated test ([yade], [box], [particles],
  [material], [walls], [shear]), the number checks they share and the workstation limits;
- run_sections: the sections of the aim and the place of a run ([target], [calibration],
  [executor]);
- sections: Config, the whole config, and the walks over its sections' keys;
- target_checks: the checks of [target] beyond one key's;
- executor_checks: the checks of [executor], parse_executor for a campaign's;
- sieve_table: the particles' sieve table read and checked row by row;
- cross_checks: the checks that read several sections together;
- annular_checks: those of the annular cell (its keys, walls, turns and bars);
- warnings: what a valid config still earns a warning for.

The [preparation] section lives in yadecal.preparation, with every fact about filling.
"""

import os
from dataclasses import replace  # tests/test_grooves.py imports it from here

from yadecal.config.annular_checks import MIN_SAMPLE_PER_DIAMETER, check_annulus, check_bars
from yadecal.config.cross_checks import (
    MIN_SIDES_PER_DIAMETER,
    PRESHEAR_KEYS,
    _check_calibration,
    _check_cell,
    _check_geometry,
    _check_grooves,
    _check_halves,
    _check_procedure,
    _check_tests,
    _check_travel,
)
from yadecal.config.executor_checks import (
    _check_executor,
    check_timeout_fits_workers,
    parse_executor,
)
from yadecal.config.run_sections import (
    LOCUS_TARGET_KEYS,
    PER_TEST_TARGET_KEYS,
    CalibrationSection,
    ExecutorSection,
    JobqueueSection,
    TargetSection,
)
from yadecal.config.scene_sections import (
    _MAX_FILL,
    _MIN_FILL,
    CELL_SHAPES,
    DEFAULT_RADIUS_REL_FUZZ,
    MATERIAL_PARAMETERS,
    MAX_JOBS,
    MAX_SEED,
    MAX_TESTS,
    BoxSection,
    MaterialSection,
    ParticlesSection,
    ShearSection,
    WallsSection,
    YadeSection,
)
from yadecal.config.sections import (
    _ABSENT_IS_NONE,
    _REQUIRED_SECTIONS,
    _SECTIONS,
    Config,
    key_defaults,
    section_table,
    section_values,
)
from yadecal.config.sieve_table import _resolve_particles
from yadecal.config.target_checks import (
    DENSEST_PACKING,
    LAB_GIVES,
    _check_errors_have_values,
    _check_lab_keys,
    _check_locus_target,
    _check_per_test_targets,
    _check_residual_target,
    _check_target_consistency,
    _check_target_source,
    density_refusal,
    per_test_refusal,
)
from yadecal.config.warnings import (
    ASTM_HEIGHT_PER_DIAMETER,
    ASTM_MIN_DIAMETER,
    ASTM_SIDES_PER_DIAMETER,
    astm_warning,
    density_friction_warning,
)
from yadecal.locus_limits import check_locus_limits
from yadecal.preparation import check_preparation, refuse_renamed
from yadecal.schema import (
    ConfigError,
    printable,  # the CLI's
    read_toml,
)
from yadecal.schema import Invalid as _Invalid
from yadecal.schema import read_section as _section
from yadecal.schema import suggest as _suggest

__all__ = [  # the names imported from yadecal.config, the private ones included
    "ASTM_HEIGHT_PER_DIAMETER", "ASTM_MIN_DIAMETER", "ASTM_SIDES_PER_DIAMETER", "CELL_SHAPES",
    "DEFAULT_RADIUS_REL_FUZZ", "DENSEST_PACKING", "LAB_GIVES", "LOCUS_TARGET_KEYS",
    "MATERIAL_PARAMETERS", "MAX_JOBS", "MAX_SEED", "MAX_TESTS", "MIN_SAMPLE_PER_DIAMETER",
    "MIN_SIDES_PER_DIAMETER", "PER_TEST_TARGET_KEYS",
    "PRESHEAR_KEYS",
    "_MAX_FILL", "_MIN_FILL", "_REQUIRED_SECTIONS", "_SECTIONS",
    "BoxSection", "CalibrationSection", "Config", "ConfigError", "ExecutorSection",
    "JobqueueSection", "MaterialSection", "ParticlesSection", "ShearSection", "TargetSection",
    "WallsSection", "YadeSection",
    "astm_warning", "check_timeout_fits_workers", "density_friction_warning",
    "density_refusal", "key_defaults", "load_config", "parse_config", "parse_executor",
    "per_test_refusal", "printable", "replace", "section_table", "section_values",
]


def parse_config(data: dict, source: str) -> Config:
    """Validate already-parsed TOML (campaigns build it); raise ConfigError at the first mistake."""
    try:
        refuse_renamed(data)
        for name in data:
            if name not in _SECTIONS:
                raise _Invalid(name, f"unknown section{_suggest(name, _SECTIONS)}")
        _check_errors_have_values(data.get("target"))
        _check_lab_keys(data.get("target"))
        sections = {}
        for name, cls in _SECTIONS.items():
            if name in data:
                sections[name] = _section(cls, data[name], name)
            elif name in _REQUIRED_SECTIONS:
                raise _Invalid(name, f"missing required section [{name}]")
            else:
                sections[name] = None if name in _ABSENT_IS_NONE else cls()
        sections["particles"] = _resolve_particles(sections["particles"], source)
        config = Config(source=source, **sections)
        if config.target is not None:
            _check_target_source(config)
            _check_residual_target(config)
            _check_locus_target(config)
            _check_per_test_targets(config)
        _check_target_consistency(config.target)
        _check_calibration(config)
        _check_tests(config)
        _check_executor(config.executor, "executor")
        check_timeout_fits_workers(config, config.executor)
        check_preparation(config)
        _check_procedure(config)
        if config.target is not None and config.shear.procedure == "jenike":
            check_locus_limits(config.target, config.shear.preshear_normal_stress)
        _check_cell(config)
        check_annulus(config)
        _check_travel(config)
        _check_geometry(config)
        check_bars(config)
        _check_halves(config)
        _check_grooves(config)
    except _Invalid as err:
        raise ConfigError(source, err.key, err.message) from None
    return config


def load_config(path: str | os.PathLike) -> Config:
    """Read and validate a TOML config."""
    return parse_config(read_toml(path), str(path))
