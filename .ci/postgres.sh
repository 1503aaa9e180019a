# Sourced by .ci/run: start a throwaway PostgreSQL server for the Optuna RDB-storage test
# (tests/test_zoo_storage.py), export SB3_DECAIRL_TEST_POSTGRES_URL, and stop and remove it on exit.
#
# Uses Debian's `postgresql` package (installed when its binaries are missing). The cluster lives in a
# temporary folder, belongs to the `postgres` user when run as root (initdb refuses root), listens
# on 127.0.0.1 at a free port only, and trusts local connections (it holds nothing but test studies).

_pg_bindir() {
    local dir
    dir=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -n 1)
    if [ -z "$dir" ] && command -v initdb >/dev/null 2>&1; then
        dir=$(dirname "$(command -v initdb)")
    fi
    echo "$dir"
}

if [ -z "$(_pg_bindir)" ]; then
    echo "postgres.sh: PostgreSQL binaries not found, installing Debian's postgresql"
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y postgresql
fi
PG_BIN=$(_pg_bindir)
if [ ! -x "$PG_BIN/initdb" ] || [ ! -x "$PG_BIN/pg_ctl" ]; then
    echo "postgres.sh: no initdb/pg_ctl in '$PG_BIN'" >&2
    return 1
fi

PG_TMP=$(mktemp -d "${TMPDIR:-/tmp}/sb3_decairl_pg.XXXXXX")
if [ "$(id -u)" = "0" ]; then
    chown postgres: "$PG_TMP"
    _pg_as() { runuser -u postgres -- "$@"; }
else
    _pg_as() { "$@"; }
fi
PG_PORT=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1]); s.close()')

_pg_stop() {
    local rc=$?
    if [ -n "${PG_TMP:-}" ] && [ -d "$PG_TMP/data" ]; then
        _pg_as "$PG_BIN/pg_ctl" -D "$PG_TMP/data" -m fast -w stop >/dev/null 2>&1 || true
    fi
    if [ -n "${PG_TMP:-}" ]; then
        rm -rf "$PG_TMP"
    fi
    return $rc
}
trap '_pg_stop' EXIT

_pg_as "$PG_BIN/initdb" -D "$PG_TMP/data" -U postgres -A trust --no-instructions >"$PG_TMP/initdb.log" 2>&1 \
    || { cat "$PG_TMP/initdb.log" >&2; return 1; }
_pg_as "$PG_BIN/pg_ctl" -D "$PG_TMP/data" -l "$PG_TMP/server.log" -w -t 60 \
    -o "-c listen_addresses=127.0.0.1 -p $PG_PORT -k $PG_TMP -c fsync=off" start >/dev/null \
    || { cat "$PG_TMP/server.log" >&2; return 1; }
_pg_as "$PG_BIN/createdb" -h 127.0.0.1 -p "$PG_PORT" -U postgres sb3_decairl_test
export SB3_DECAIRL_TEST_POSTGRES_URL="postgresql+psycopg://postgres@127.0.0.1:$PG_PORT/sb3_decairl_test"
echo "postgres.sh: $("$PG_BIN/postgres" --version) at $SB3_DECAIRL_TEST_POSTGRES_URL"
