"""What the scripts share (each script in ``scripts/`` is an argparse front end over lcw):

- argument types with ranges (:func:`number`, :data:`positive_int`, :data:`positive_float`,
  :mod:`lcw.cli.arguments`);
- the controller options (:func:`add_controller_arguments`, :func:`controller_spec`, :func:`controller_ref`,
  :mod:`lcw.cli.controller_args`);
- the sweep options (:func:`add_sweep_arguments`, :func:`sweep_options`, :func:`open_sweep`,
  :mod:`lcw.cli.sweep_args`);
- the disturbance options (:func:`add_disturbance_arguments`, :func:`disturbances_from_args`,
  :func:`check_step_time`, :mod:`lcw.cli.disturbance_args`);
- the MuJoCo engine's options, ``--control-rate`` and ``--engine-set PATH=VALUE``
  (:func:`add_engine_arguments`, :func:`engine_from_args`, :mod:`lcw.cli.engine_args`);
- the output (:func:`write_json`, :func:`arguments_record`, :func:`writable`, :mod:`lcw.cli.output`);
- the options of ``scripts/disturb.py``'s suites and the settings they make (:mod:`lcw.cli.suite_args`).

A bad option ends with a usage message naming it (exit status 2), never a traceback.
"""

from lcw.cli.arguments import number, positive_float, positive_int
from lcw.cli.controller_args import (
    add_controller_arguments,
    controller_names,
    controller_ref,
    controller_spec,
    write_controller_settings,
)
from lcw.cli.disturbance_args import (
    add_disturbance_arguments,
    check_step_time,
    disturbances_from_args,
    push_argument,
    random_push_argument,
)
from lcw.cli.engine_args import add_engine_arguments, engine_from_args, engine_of
from lcw.cli.output import arguments_record, writable, write_json
from lcw.cli.sweep_args import add_sweep_arguments, open_sweep, sweep_options

__all__ = [
    "add_controller_arguments",
    "controller_names",
    "add_disturbance_arguments",
    "add_engine_arguments",
    "arguments_record",
    "add_sweep_arguments",
    "check_step_time",
    "controller_ref",
    "controller_spec",
    "write_controller_settings",
    "disturbances_from_args",
    "engine_from_args",
    "engine_of",
    "number",
    "open_sweep",
    "positive_float",
    "positive_int",
    "push_argument",
    "random_push_argument",
    "sweep_options",
    "writable",
    "write_json",
]
