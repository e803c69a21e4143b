#!/usr/bin/env bash
# Static checks of docker/ (no Docker engine runs on these machines):
#  1. every local COPY source of the Dockerfile exists in the repository;
#  2. every COPY --from=build source is produced by the build stage (the repo tree, or build/magnav);
#  3. the build stage calls the project's install script and build script;
#  4. the image's command is a subcommand that `magnav --help` lists;
#  5. the runtime stage runs as a non-root user, exposes 8080, has a HEALTHCHECK on /healthz and a
#     volume for the database; compose.yaml maps the port, the volume, the token and a restart policy;
#  6. hadolint, when installed (Debian has no package for it: then this says it was skipped).
set -u
root=${1:?usage: check_docker.sh ROOT MAGNAV_BINARY}
magnav=${2:?usage: check_docker.sh ROOT MAGNAV_BINARY}
df="$root/docker/Dockerfile"; compose="$root/docker/compose.yaml"
fail=0
bad() { echo "FAIL: $*"; fail=1; }
ok() { echo "ok: $*"; }

[ -f "$df" ] || { echo "FAIL: $df missing"; exit 1; }
# Join continued lines.
joined=$(sed -e ':a' -e '/\\$/N; s/\\\n//; ta' "$df")

while read -r line; do
  set -- $line
  shift
  from=""
  args=()
  for a in "$@"; do
    case "$a" in --from=*) from=${a#--from=} ;; --*) ;; *) args+=("$a") ;; esac
  done
  n=${#args[@]}
  srcs=("${args[@]:0:$((n-1))}")
  for s in "${srcs[@]}"; do
    if [ -z "$from" ]; then
      [ -e "$root/$s" ] && ok "COPY source $s exists" || bad "COPY source $s does not exist"
    else
      rel=${s#/src/}
      if [ "$rel" = "build/magnav" ]; then ok "COPY --from=$from $s is built by the build stage"
      elif [ -e "$root/$rel" ]; then ok "COPY --from=$from $s exists in the repository"
      else bad "COPY --from=$from $s is neither built nor in the repository"; fi
    fi
  done
done < <(printf '%s\n' "$joined" | grep -E '^COPY ')

build_stage=$(printf '%s\n' "$joined" | awk '/^FROM .* AS build/{f=1} /^FROM .* AS runtime/{f=0} f')
grep -q 'tools/install-deps.sh' <<<"$build_stage" && ok "build stage calls tools/install-deps.sh" || bad "build stage does not call tools/install-deps.sh"
grep -q 'tools/build.sh' <<<"$build_stage" && ok "build stage calls tools/build.sh" || bad "build stage does not call tools/build.sh"
grep -qE '^FROM debian:bookworm' <<<"$joined" && ok "based on Debian bookworm" || bad "not based on Debian bookworm"

cmd=$(printf '%s\n' "$joined" | grep -E '^CMD ' | tail -1 | sed -E 's/^CMD \[ *"([a-z]+)".*/\1/')
if "$magnav" --help | grep -qE "^  $cmd "; then ok "CMD subcommand '$cmd' is listed by magnav --help"
else bad "CMD subcommand '$cmd' is not listed by magnav --help"; fi

runtime=$(printf '%s\n' "$joined" | awk '/^FROM .* AS runtime/{f=1} f')
user=$(grep -E '^USER ' <<<"$runtime" | tail -1 | awk '{print $2}')
[ -n "$user" ] && [ "$user" != root ] && [ "$user" != 0 ] && ok "runs as non-root user $user" || bad "runtime stage does not run as a non-root user"
grep -qE '^EXPOSE 8080' <<<"$runtime" && ok "exposes 8080" || bad "does not expose 8080"
grep -qE '^HEALTHCHECK .*/healthz' <<<"$runtime" && ok "HEALTHCHECK on /healthz" || bad "no HEALTHCHECK on /healthz"
grep -qE '^VOLUME ' <<<"$runtime" && ok "database volume" || bad "no VOLUME for the database"
dbdir=$(grep -E '^VOLUME ' <<<"$runtime" | sed -E 's/.*"([^"]+)".*/\1/')
grep -q -- "--db\", \"$dbdir/" <<<"$runtime" && ok "the database path is inside the volume" || bad "the --db path is not inside the volume $dbdir"

if [ -f "$compose" ]; then
  grep -q '8080:8080' "$compose" && ok "compose maps 8080" || bad "compose does not map 8080"
  grep -q 'MAGNAV_OPERATOR_TOKEN' "$compose" && ok "compose passes the operator token" || bad "compose does not pass MAGNAV_OPERATOR_TOKEN"
  grep -qE '^\s+restart: ' "$compose" && ok "compose has a restart policy" || bad "compose has no restart policy"
  grep -q -- "$dbdir" "$compose" && ok "compose mounts the data volume at $dbdir" || bad "compose does not mount $dbdir"
else
  bad "docker/compose.yaml missing"
fi

if command -v hadolint >/dev/null 2>&1; then
  hadolint "$df" && ok "hadolint" || bad "hadolint"
else
  echo "skipped: hadolint is not installed (no Debian package); lint not run"
fi
exit $fail
