"""Settings made of frozen dataclasses: settings files (:mod:`lcw.config.codec`, TOML) and changes by
dotted path (:mod:`lcw.config.overrides`, the scripts' ``--set PATH=VALUE``)."""

from lcw.config.codec import dumps, from_data, known, loads, read, to_data, write
from lcw.config.overrides import with_overrides

__all__ = ["dumps", "from_data", "known", "loads", "read", "to_data", "with_overrides", "write"]
