# shellcheck shell=bash
# raise_unix_qlen [N]: the unix: bus gives each receiver at most net.unix.max_dgram_qlen + 1
# unread frames (kernel default 10), so a process that stalls briefly loses frames. Raise the
# limit to N (default 512) where we may (root, writable /proc/sys), and say what happened.
raise_unix_qlen() {
  local want=${1:-512} f=/proc/sys/net/unix/max_dgram_qlen cur
  cur=$(cat "$f" 2>/dev/null) || { echo "unix bus: cannot read $f; receive queues stay at the kernel default" >&2; return 0; }
  if (( cur >= want )); then return 0; fi
  if echo "$want" > "$f" 2>/dev/null; then
    echo "unix bus: raised net.unix.max_dgram_qlen from $cur to $want (receive queue per node)" >&2
  else
    echo "unix bus: net.unix.max_dgram_qlen is $cur and cannot be raised here (not root?): a node that stalls for more than $((cur + 1)) frames loses frames (counted)" >&2
  fi
}
