-- wrk -t2 -c64 -d10s -s tests/server/bench/state.lua http://127.0.0.1:8080
-- GET /api/v1/state with keep-alive; reports non-2xx responses at the end.
wrk.method = "GET"
wrk.path = "/api/v1/state"
local errors = 0
response = function(status, headers, body)
  if status ~= 200 then errors = errors + 1 end
end
done = function(summary, latency, requests)
  io.write(string.format("non-200: %d\n", summary.errors.status))
end
