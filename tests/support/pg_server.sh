#!/usr/bin/env bash
# A PostgreSQL server of the tests' own, from Debian's postgresql package: its own cluster in a
# folder of its own, on a Unix socket in that folder only (no TCP port), run by the calling user,
# or by nobody when that is root (the server refuses to run as root).
#
#   pg_server.sh start DIR   creates and starts it; prints the database's URL
#   pg_server.sh stop DIR    stops it (fast shutdown) and removes DIR
set -euo pipefail
cmd=$1 dir=$2
bin=$(ls -d /usr/lib/postgresql/*/bin 2> /dev/null | sort -V | tail -n 1)
[[ -x $bin/initdb ]] || { echo "pg_server.sh: no PostgreSQL server (scripts/install-deps installs postgresql)" >&2; exit 1; }
as=()
if [[ $(id -u) -eq 0 ]]; then as=(runuser -u nobody --); fi
mkdir -p "$dir"
cd "$dir"  # the server's user may not enter the caller's folder
case $cmd in
  start)
    chmod 755 "$dir"
    [[ ${#as[@]} -eq 0 ]] || chown nobody: "$dir"
    "${as[@]}" "$bin/initdb" -D "$dir/data" -U gyrocal --auth=trust -E UTF8 > "$dir/initdb.log" 2>&1 ||
      { cat "$dir/initdb.log" >&2; exit 1; }
    "${as[@]}" "$bin/pg_ctl" -D "$dir/data" -l "$dir/server.log" -w -t 60 \
      -o "-k $dir -c listen_addresses= -p 5432 -c fsync=on" start > /dev/null ||
      { cat "$dir/server.log" >&2; exit 1; }
    "${as[@]}" "$bin/createdb" -h "$dir" -p 5432 -U gyrocal gyro
    echo "postgresql://gyrocal@/gyro?host=$dir&port=5432"
    ;;
  stop)
    "${as[@]}" "$bin/pg_ctl" -D "$dir/data" -m fast -w stop > /dev/null 2>&1 || true
    rm -rf "$dir"
    ;;
  *) echo "usage: pg_server.sh start|stop DIR" >&2; exit 2 ;;
esac
