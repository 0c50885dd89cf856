# Two packseq servers sharing their sessions in Redis, behind Caddy (TLS); from the repository root:
#   PACKSEQ_TOKEN=$(openssl rand -hex 16) PACKSEQ_DOMAIN=packseq.example.org docker compose -f deploy/compose.yaml up
# The model file is read from ./models/model.json (shared storage: the same file for every server).
services:
  redis:
    image: redis:7-alpine
    command: ["redis-server", "--save", "", "--appendonly", "no", "--maxmemory", "256mb"]
    restart: unless-stopped

  packseq-a: &packseq
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    command: ["--model", "/models/model.json", "--sessions", "redis://redis:6379/0", "--workers", "2"]
    environment:
      PACKSEQ_TOKEN: ${PACKSEQ_TOKEN:?set PACKSEQ_TOKEN}
    volumes:
      - ../models:/models:ro
    depends_on:
      - redis
    restart: unless-stopped

  packseq-b: *packseq

  proxy:
    image: caddy:2
    ports:
      - "443:443"
      - "80:80"
    environment:
      PACKSEQ_DOMAIN: ${PACKSEQ_DOMAIN:?set PACKSEQ_DOMAIN}
    volumes:
      - ./Caddyfile:/etc/caddy/Caddyfile:ro
    depends_on:
      - packseq-a
      - packseq-b
    restart: unless-stopped
