"""robocell.export: plan.json (schema, atomic writer) and robot programs.

    write_plan(plan, path) / read_plan(path) / validate_plan(plan) / check_plan(plan)
    export_programs(plan, out_dir) -> {file name: path}   ABB RAPID .mod, KUKA KRL .src,
                                                           PLC interlocks.csv
    rapid_module / krl_program / interlock_table   one file's text
    parse_rapid / parse_krl / parse_interlocks     read back what the exporters write
    check_programs(plan, out_dir) -> [str]          written programs still match the plan
    robot_entry(name, segments, sync_plan)         the plan.json robots[] entry
See docs/programs.md.
"""
from robocell.export.build import robot_entry
from robocell.export.plan import (PlanError, atomic_write_text, check_plan, read_plan,
                                  schema_path, validate_plan, write_plan)
from robocell.export.programs import (check_programs, export_programs, interlock_table, krl_program,
                                      parse_interlocks, parse_krl, parse_rapid, program_steps,
                                      rapid_module)

__all__ = ["write_plan", "read_plan", "validate_plan", "check_plan", "schema_path", "PlanError",
           "atomic_write_text", "export_programs", "rapid_module", "krl_program",
           "interlock_table", "parse_rapid", "parse_krl", "parse_interlocks", "program_steps",
           "robot_entry", "check_programs"]
