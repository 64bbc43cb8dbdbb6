#!/usr/bin/env bash
# Installs gyrocal into a temporary prefix and builds and runs a project that finds it with
# find_package(gyrocal).
set -euo pipefail
build_dir=$1
source_dir=$2
prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT
cmake --install "$build_dir" --prefix "$prefix/install" >/dev/null
cmake -S "$source_dir/tests/package/consumer" -B "$prefix/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix/install" >/dev/null
cmake --build "$prefix/build" >/dev/null
"$prefix/build/consumer"
"$prefix/build/runtime_consumer"
test -x "$prefix/install/bin/gyrocal"
# The Python module, when it was built: installed beside the library, it imports from there (the
# folder Debian's python3 takes for this prefix) and compensates.
if [[ -d "$build_dir/python/gyrocal" ]]; then
  site=$(find "$prefix/install/lib" -type d -name dist-packages | head -n 1)
  test -f "$site/gyrocal/__init__.pyi"
  (cd "$prefix" && PYTHONPATH="$site" /usr/bin/python3 -c '
import gyrocal, numpy as np
assert gyrocal.__file__.startswith("'"$site"'"), gyrocal.__file__
m = gyrocal.Model.from_dict({"format": "gyrocal.model/1", "type": "linear", "bias_dps": [1, 2, 3],
                             "K": [[2, 0, 0], [0, 1, 0], [0, 0, 1]]})
w = m.compensate(np.array([[3.0, 2.0, 3.0]]))
assert np.allclose(w, [[1, 0, 0]]), w
')
fi
