#!/usr/bin/env bash
# Builds and runs bench.cpp against the Pinocchio of `pip install pin cmeel-eigen`, for the 6R
# arm and for the whole robot. Not part of CI: a measurement tool.
# Usage: bash tools/pinocchio_bench/run.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
sp=$(python3 -c "import site; print(site.getsitepackages()[0])")
prefix="$sp/cmeel.prefix"
out=$(mktemp -d)
g++ -O3 -DNDEBUG -march=x86-64-v2 -std=c++17 \
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_MPL_LIMIT_LIST_SIZE=30 \
  -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
  tools/pinocchio_bench/bench.cpp -o "$out/bench" \
  -I"$prefix/include" -I"$prefix/include/eigen3" -L"$prefix/lib" -lpinocchio_default \
  -Wl,-rpath,"$prefix/lib"
"$out/bench"
"$out/bench" whole
