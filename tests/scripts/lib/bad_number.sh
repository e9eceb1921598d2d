# Sourced by the bench tools' bad-number tests: bad WANT ARGS... runs "$prog" (set by the caller)
# with ARGS and expects exit 2 and ONE stderr line "$(basename "$prog"): error: ...WANT...";
# a mismatch prints FAIL and sets fails=1 (the caller exits with it).
bad() {
  local want=$1 rc=0 err name
  shift
  name=$(basename "$prog")
  err=$("$prog" "$@" 2>&1 >/dev/null) || rc=$?
  if [[ $rc != 2 || $(wc -l <<<"$err") != 1 || $err != "$name: error: "*"$want"* ]]; then
    echo "FAIL '$*': exit $rc, '$err' (want exit 2 and one line naming '$want')"; fails=1
  else
    echo "ok '$*': $err"
  fi
}
