"""The mutation check (tests/test_mutations.py): faults planted in a copy of the package, each
run against a subset of the default suite; prints every fault and the tests that caught it.
About 2 minutes on 2 cores (the kernels recompile for every mutant)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1] / "tests" / "test_mutations.py"


def main() -> None:
    """Run the mutation check and print its list (nothing is asserted here)."""
    spec = importlib.util.spec_from_file_location("ehbench_test_mutations", TESTS)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import {TESTS}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    module.main()
