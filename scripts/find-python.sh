#!/usr/bin/env bash
# Print the path of a Python >= 3.12 interpreter, or explain and fail.
# Order: $PYTHON, python3.13/3.12 on PATH, pyenv versions, then plain python3.
set -u
ok() { "$1" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 12) else 1)' 2>/dev/null; }
candidates=()
[ -n "${PYTHON:-}" ] && candidates+=("$PYTHON")
for name in python3.13 python3.12; do  # the versions requirements.lock is tested on
  command -v "$name" >/dev/null 2>&1 && candidates+=("$(command -v "$name")")
done
for dir in "${PYENV_ROOT:-$HOME/.pyenv}"/versions/3.1[2-9]*; do
  [ -x "$dir/bin/python3" ] && candidates+=("$dir/bin/python3")
done
command -v python3 >/dev/null 2>&1 && candidates+=("$(command -v python3)")
for py in "${candidates[@]}"; do
  if ok "$py"; then
    # pyenv shims exist for versions that are not selected: resolve to a runnable binary
    real=$("$py" -c 'import sys; print(sys.executable)' 2>/dev/null) && { echo "$real"; exit 0; }
  fi
done
echo "make setup: no Python >= 3.12 found (tried: ${candidates[*]:-nothing}). Install python3.12 or newer, or set PYTHON=/path/to/python3.12." >&2
exit 1
