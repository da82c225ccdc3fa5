"""``plugin-broken``: a controller module that fails to import (a missing dependency)."""

from __future__ import annotations

import nao_test_plugins_missing_dependency  # noqa: F401 - the failure under test


class BrokenController:  # pragma: no cover - never reached
    pass
