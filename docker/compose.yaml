# docker compose -f docker/compose.yaml up -d --build
# Set the operator token first:  export MAGNAV_OPERATOR_TOKEN=$(openssl rand -hex 16)
services:
  magnav:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: magnav:latest
    restart: unless-stopped
    ports:
      - "8080:8080"
    environment:
      MAGNAV_OPERATOR_TOKEN: "${MAGNAV_OPERATOR_TOKEN:?set MAGNAV_OPERATOR_TOKEN}"
      # Host names the dashboard is opened by (IP addresses and localhost always work).
      MAGNAV_ALLOWED_HOSTS: "${MAGNAV_ALLOWED_HOSTS:-}"
    volumes:
      - magnav-data:/var/lib/magnav
    # The control loop runs SCHED_FIFO (server.control_loop_realtime_priority); without these
    # it stays a normal thread (/metrics magnav_loop_nice_applied 0).
    cap_add:
      - SYS_NICE
    ulimits:
      rtprio: 99
    stop_signal: SIGTERM
    stop_grace_period: 10s

volumes:
  magnav-data:
