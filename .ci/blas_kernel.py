"""Can this machine run numpy's OpenBLAS with kernel NAME? Exit 0 if so;
otherwise print why not and exit 1 (CI then skips the tests for NAME).

    python .ci/blas_kernel.py Haswell
"""

import json
import os
import platform
import subprocess
import sys

NEEDS = {"Haswell": "avx2", "Sandybridge": "avx", "SkylakeX": "avx512f", "Cooperlake": "avx512_bf16"}
PROBE = ("import json, numpy, threadpoolctl; "
         "print(json.dumps([i for i in threadpoolctl.threadpool_info() "
         "if i.get('internal_api') == 'openblas']))")


def main(name: str) -> int:
    if platform.machine() not in ("x86_64", "AMD64"):
        print(f"skipped {name}: not an x86-64 machine ({platform.machine()})")
        return 1
    flag = NEEDS.get(name)
    try:
        flags = open("/proc/cpuinfo").read().split()
    except OSError:
        flags = []
    if flag is None or flag not in flags:
        print(f"skipped {name}: the CPU lacks {flag or 'a known feature for it'}")
        return 1
    env = {**os.environ, "OPENBLAS_CORETYPE": name}
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True)
    libs = json.loads(out.stdout or "[]") if out.returncode == 0 else []
    if not libs:
        print(f"skipped {name}: numpy does not use OpenBLAS here")
        return 1
    got = libs[0].get("architecture")
    if str(got).lower() != name.lower():
        print(f"skipped {name}: OpenBLAS runs kernel {got} when asked for {name}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
