#!/usr/bin/env bash
# TLS, mutual TLS and bearer tokens between the real programs, with certificates made here by
# openssl: a CA signs the server's certificate (for localhost and 127.0.0.1) and a client's; a
# second, unrelated CA signs an impostor client's. Each case runs the voxelize CLI (and
# voxelize-load) against a voxelizer-server and checks the outcome and the message.
# usage: security_e2e_test.sh BUILD_DIR DATA_DIR
set -euo pipefail
build=$1
data=$2
work=$(mktemp -d)
server_pid=""
server_exit_failures=0
# A server must exit 0 on SIGTERM (under ASan, a leak report at exit makes that non-zero).
stop_server() {
  if [ -n "$server_pid" ]; then
    kill -TERM "$server_pid" 2>/dev/null || true
    local rc=0
    wait "$server_pid" 2>/dev/null || rc=$?
    if [ "$rc" != 0 ]; then
      echo "FAIL: the server exited $rc after SIGTERM:"
      tail -30 "$work/server.log"
      server_exit_failures=$((server_exit_failures + 1))
    fi
  fi
  server_pid=""
}
trap 'stop_server; rm -rf "$work"' EXIT

# --- certificates --------------------------------------------------------------------------
pki=$work/pki
mkdir -p "$pki"
make_ca() {  # NAME
  openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj "/CN=$1" \
    -keyout "$pki/$1.key" -out "$pki/$1.pem" 2> /dev/null
}
sign() {  # NAME CA EXTENSIONS
  openssl req -newkey rsa:2048 -nodes -subj "/CN=$1" -keyout "$pki/$1.key" -out "$pki/$1.csr" 2> /dev/null
  printf '%s\n' "$3" > "$pki/$1.ext"
  openssl x509 -req -in "$pki/$1.csr" -CA "$pki/$2.pem" -CAkey "$pki/$2.key" -CAcreateserial \
    -days 2 -extfile "$pki/$1.ext" -out "$pki/$1.pem" 2> /dev/null
}
make_ca test-ca
make_ca other-ca
sign server test-ca "subjectAltName=DNS:localhost,IP:127.0.0.1
extendedKeyUsage=serverAuth"
sign client test-ca "extendedKeyUsage=clientAuth"
sign impostor other-ca "extendedKeyUsage=clientAuth"
# The renewed server certificate of the rotation cases, from the other CA (so that which one the
# server presents shows in which CA a client must trust).
sign renewed other-ca "subjectAltName=DNS:localhost,IP:127.0.0.1
extendedKeyUsage=serverAuth"

# --- helpers -------------------------------------------------------------------------------
start_server() {  # FLAGS...
  stop_server
  rm -f "$work/port"
  "$build/server/voxelizer-server" --listen 127.0.0.1:0 --port-file "$work/port" --workers 1 \
    --backend cpu --log-level warn "$@" 2> "$work/server.log" &
  server_pid=$!
  for _ in $(seq 100); do [ -s "$work/port" ] && break; sleep 0.1; done
  [ -s "$work/port" ] || { echo "FAIL: server did not start with $*"; cat "$work/server.log"; exit 1; }
  port=$(cat "$work/port")
}
passed=0
failed=0
pass() { echo "ok: $1"; passed=$((passed + 1)); }
fail() { echo "FAIL: $1"; failed=$((failed + 1)); }

# Voxelizes the teapot through the running server with the given client flags.
voxelize() {  # TARGET FLAGS...
  local target=$1
  shift
  "$build/client/voxelize" "$data/teapot.obj" -o "$work/out.binvox" -r 24 --server "$target" \
    --retries 0 --deadline 10s --quiet "$@" 2> "$work/err"
}
expect_ok() {  # WHAT TARGET FLAGS...
  local what=$1
  shift
  rm -f "$work/out.binvox"
  if voxelize "$@" && cmp -s "$work/out.binvox" "$work/local.binvox"; then pass "$what"
  else fail "$what: $(cat "$work/err")"; fi
}
expect_refused() {  # WHAT PATTERN TARGET FLAGS...
  local what=$1 pattern=$2
  shift 2
  if voxelize "$@"; then fail "$what: the call succeeded"
  elif grep -qiE "$pattern" "$work/err"; then pass "$what"
  else fail "$what: the error does not match '$pattern': $(cat "$work/err")"; fi
}

"$build/client/voxelize" "$data/teapot.obj" -o "$work/local.binvox" -r 24 --local --backend cpu --quiet

# --- TLS -----------------------------------------------------------------------------------
start_server --tls-cert "$pki/server.pem" --tls-key "$pki/server.key"
expect_ok "TLS: the client verifying against the CA gets the local voxels" \
  "localhost:$port" --tls-ca "$pki/test-ca.pem"
expect_ok "TLS: an IP target verifies against the certificate's IP SAN" \
  "127.0.0.1:$port" --tls-ca "$pki/test-ca.pem"
expect_refused "TLS: a plaintext client is refused" "UNAVAILABLE" "localhost:$port"
expect_refused "TLS: a client trusting another CA is refused" "UNAVAILABLE" \
  "localhost:$port" --tls-ca "$pki/other-ca.pem"
expect_refused "TLS: a name the certificate does not hold is refused" "UNAVAILABLE" \
  "localhost:$port" --tls-ca "$pki/test-ca.pem" --tls-server-name voxelizer.example
if "$build/client/voxelize" --health "localhost:$port" --tls-ca "$pki/test-ca.pem" > "$work/health" &&
   grep -q SERVING "$work/health"; then pass "TLS: --health over TLS"
else fail "TLS: --health over TLS: $(cat "$work/health")"; fi

# --- mutual TLS ----------------------------------------------------------------------------
start_server --tls-cert "$pki/server.pem" --tls-key "$pki/server.key" --tls-client-ca "$pki/test-ca.pem"
expect_ok "mTLS: a client certificate from the client CA is accepted" \
  "localhost:$port" --tls-ca "$pki/test-ca.pem" --tls-cert "$pki/client.pem" --tls-key "$pki/client.key"
expect_refused "mTLS: a client without a certificate is refused" "UNAVAILABLE" \
  "localhost:$port" --tls-ca "$pki/test-ca.pem"
expect_refused "mTLS: a certificate from another CA is refused" "UNAVAILABLE" \
  "localhost:$port" --tls-ca "$pki/test-ca.pem" --tls-cert "$pki/impostor.pem" --tls-key "$pki/impostor.key"

# --- certificate rotation without a restart ------------------------------------------------
# The server reads copies that the test replaces as a Secret update would (new files renamed in).
live=$work/live
mkdir -p "$live"
cp "$pki/server.pem" "$live/cert.pem"; cp "$pki/server.key" "$live/key.pem"; cp "$pki/test-ca.pem" "$live/ca.pem"
start_server --tls-cert "$live/cert.pem" --tls-key "$live/key.pem" --tls-client-ca "$live/ca.pem" \
  --tls-reload-seconds 1
client=(--tls-cert "$pki/client.pem" --tls-key "$pki/client.key")
expect_ok "rotation: before, the first certificate" "localhost:$port" --tls-ca "$pki/test-ca.pem" "${client[@]}"
cp "$pki/renewed.pem" "$live/cert.new"; cp "$pki/renewed.key" "$live/key.new"; cp "$pki/other-ca.pem" "$live/ca.new"
mv "$live/key.new" "$live/key.pem"; mv "$live/cert.new" "$live/cert.pem"; mv "$live/ca.new" "$live/ca.pem"
sleep 2.5
expect_ok "rotation: the renewed certificate and client CA are used without a restart" "localhost:$port" \
  --tls-ca "$pki/other-ca.pem" --tls-cert "$pki/impostor.pem" --tls-key "$pki/impostor.key"
expect_refused "rotation: a client trusting only the old CA is refused" "UNAVAILABLE" "localhost:$port" \
  --tls-ca "$pki/test-ca.pem" "${client[@]}"
expect_refused "rotation: a client certificate from the old client CA is refused" "UNAVAILABLE" \
  "localhost:$port" --tls-ca "$pki/other-ca.pem" "${client[@]}"
start_server --tls-cert "$live/cert.pem" --tls-key "$live/key.pem" --tls-reload-seconds 0
cp "$pki/server.pem" "$live/cert.new"; cp "$pki/server.key" "$live/key.new"
mv "$live/key.new" "$live/key.pem"; mv "$live/cert.new" "$live/cert.pem"
sleep 1.5
expect_ok "rotation: --tls-reload-seconds 0 keeps the certificate read at start" "localhost:$port" \
  --tls-ca "$pki/other-ca.pem"

# --- bearer tokens (with mutual TLS, and over plaintext) -----------------------------------
printf '# rotated monthly\nfirst-token-0123456789\n\nsecond-token-abcdef\n' > "$work/tokens"
printf 'second-token-abcdef\n' > "$work/good"
printf 'second-token-abcdeX\n' > "$work/bad"
mtls=(--tls-ca "$pki/test-ca.pem" --tls-cert "$pki/client.pem" --tls-key "$pki/client.key")
start_server --tls-cert "$pki/server.pem" --tls-key "$pki/server.key" --tls-client-ca "$pki/test-ca.pem" \
  --auth-token-file "$work/tokens"
expect_ok "token: a listed token is accepted (mTLS)" "localhost:$port" "${mtls[@]}" --auth-token-file "$work/good"
expect_refused "token: no token is UNAUTHENTICATED" "UNAUTHENTICATED.*bearer token" "localhost:$port" "${mtls[@]}"
expect_refused "token: a wrong token is UNAUTHENTICATED" "UNAUTHENTICATED.*not accepted" \
  "localhost:$port" "${mtls[@]}" --auth-token-file "$work/bad"
if "$build/client/voxelize-load" --target "localhost:$port" "${mtls[@]}" --auth-token-file "$work/good" \
     -n 6 -c 2 -r 16 --format json "$data/teapot.obj" > "$work/load.json" &&
   grep -q '"errors":0,' "$work/load.json"; then pass "token: voxelize-load with mTLS and a token, 0 errors"
else fail "token: voxelize-load: $(cat "$work/load.json")"; fi
if "$build/client/voxelize-load" --target "localhost:$port" "${mtls[@]}" -n 2 -c 1 -r 16 --format json \
     --max-error-rate 1 "$data/teapot.obj" > "$work/load.json" &&
   grep -q '"UNAUTHENTICATED":2' "$work/load.json"; then pass "token: voxelize-load without a token reports UNAUTHENTICATED"
else fail "token: voxelize-load without a token: $(cat "$work/load.json")"; fi

start_server --auth-token-file "$work/tokens"
expect_ok "token: plaintext with a token" "127.0.0.1:$port" --auth-token-file "$work/good"
grep -q "bearer tokens over plaintext" "$work/server.log" && pass "token: tokens over plaintext are warned about" ||
  fail "token: no warning for tokens over plaintext: $(cat "$work/server.log")"
if "$build/client/voxelize" --health "127.0.0.1:$port" > "$work/health" && grep -q SERVING "$work/health"; then
  pass "token: health stays open without a token"
else fail "token: health without a token: $(cat "$work/health")"; fi
# Rotation: the server looks at the file at most once a second.
printf 'third-token-rotated\n' > "$work/tokens.new"
mv "$work/tokens.new" "$work/tokens"
printf 'third-token-rotated\n' > "$work/third"
sleep 1.2
expect_ok "token: a rotated file's new token is accepted without a restart" "127.0.0.1:$port" \
  --auth-token-file "$work/third"
expect_refused "token: the rotated-out token is refused" "UNAUTHENTICATED" "127.0.0.1:$port" \
  --auth-token-file "$work/good"
printf 'has two tokens\n' > "$work/tokens.new"
mv "$work/tokens.new" "$work/tokens"
sleep 1.2
expect_ok "token: an unusable new file keeps the old tokens" "127.0.0.1:$port" --auth-token-file "$work/third"
grep -q "keeping the 1 tokens" "$work/server.log" && pass "token: the unusable file is logged" ||
  fail "token: no warning for the unusable file: $(cat "$work/server.log")"
stop_server

# --- start-up errors name the flag ---------------------------------------------------------
start_error() {  # WHAT PATTERN FLAGS...
  local what=$1 pattern=$2
  shift 2
  if timeout 60 "$build/server/voxelizer-server" --listen 127.0.0.1:0 --backend cpu --workers 1 "$@" \
       > /dev/null 2> "$work/start.err"; then fail "$what: the server started"
  elif grep -qE -- "$pattern" "$work/start.err"; then pass "$what"
  else fail "$what: $(cat "$work/start.err")"; fi
}
start_error "start: --tls-cert without --tls-key" "--tls-cert and --tls-key go together" --tls-cert "$pki/server.pem"
start_error "start: a key file that is not PEM" "--tls-key .*no PEM PRIVATE KEY" \
  --tls-cert "$pki/server.pem" --tls-key "$work/good"
start_error "start: a missing certificate file" "--tls-cert .*cannot be read" \
  --tls-cert "$work/nothing.pem" --tls-key "$pki/server.key"
start_error "start: a certificate whose key is another's" "--tls-key .* is not the private key of --tls-cert" \
  --tls-cert "$pki/server.pem" --tls-key "$pki/client.key"
openssl pkey -in "$pki/server.key" -aes256 -passout pass:secret -out "$pki/encrypted.key" 2> /dev/null
start_error "start: a passphrase-protected key (and no prompt)" "--tls-key .*passphrase-protected key is not supported" \
  --tls-cert "$pki/server.pem" --tls-key "$pki/encrypted.key"
start_error "start: --tls-reload-seconds out of range" "--tls-reload-seconds.*needs seconds" \
  --tls-cert "$pki/server.pem" --tls-key "$pki/server.key" --tls-reload-seconds 999999
start_error "start: --tls-client-ca without a certificate" "--tls-client-ca needs" --tls-client-ca "$pki/test-ca.pem"
: > "$work/empty-tokens"
start_error "start: a token file without tokens" "--auth-token-file .*no token" --auth-token-file "$work/empty-tokens"
if "$build/client/voxelize" "$data/teapot.obj" -o "$work/x.binvox" -r 8 --server localhost:1 \
     --tls-cert "$pki/client.pem" 2> "$work/err"; then fail "client: --tls-cert without --tls-key accepted"
elif grep -q -- "--tls-cert and --tls-key go together" "$work/err"; then pass "client: --tls-cert without --tls-key"
else fail "client: --tls-cert without --tls-key: $(cat "$work/err")"; fi

echo "$passed passed, $failed failed, $server_exit_failures servers not exiting 0"
[ "$failed" = 0 ] && [ "$server_exit_failures" = 0 ]
