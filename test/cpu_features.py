"""Run pytest again with numpy's dispatched SIMD kernels off, on its baseline kernels only.

numpy runs each ufunc with the kernel of the highest CPU features it found above the
baseline it was built for (AVX2, AVX-512, ...); a kernel may round a result an ulp apart
from another's and from libm's. Once as the machine dispatches and once here, a test that
depends on one kernel's rounding fails on any machine that has a second kernel.

Usage: python test/cpu_features.py [pytest arguments]. Where numpy found no feature above
its baseline, the first run had the baseline kernels already: nothing is run again.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np

VARIABLE = "NPY_DISABLE_CPU_FEATURES"
FOUND = "import numpy; print(numpy.show_config(mode='dicts')['SIMD Extensions'].get('found', []))"


def simd_extensions() -> dict[str, list[str]]:
    """numpy's runtime view of the CPU: 'baseline' and the dispatch targets 'found' here
    (those of np.show_runtime; the key is missing when none is)."""
    return np.show_config(mode="dicts")["SIMD Extensions"]


def main(pytest_args: list[str]) -> int:
    simd = simd_extensions()
    found, baseline = simd.get("found", []), ", ".join(simd["baseline"])
    if not found:
        print(f"numpy found no CPU features above its baseline {baseline}: no second pass")
        return 0
    disabled = " ".join([*os.environ.get(VARIABLE, "").split(), *found])
    env = dict(os.environ, **{VARIABLE: disabled})
    check = subprocess.run([sys.executable, "-c", FOUND], env=env, capture_output=True, text=True)
    if check.returncode:
        print(f'numpy refuses {VARIABLE}="{disabled}": {check.stderr.strip().splitlines()[-1]}')
        return 1
    print(
        f"numpy found {', '.join(found)} above its baseline {baseline}: again with"
        f' {VARIABLE}="{disabled}" (then numpy finds {check.stdout.strip()})',
        flush=True,
    )
    return subprocess.call([sys.executable, "-m", "pytest", *pytest_args], env=env)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
