# A class on several machines: nginx, Redis, PostgreSQL and app containers.
#   docker compose -f deploy/compose.yaml up --build
# Students open http://<host>/ ; see deploy/README.md for TLS (wss://) and scaling.
services:
  nginx:
    image: nginx:1.27
    ports: ["80:80"]
    volumes:
      - ./nginx/nginx.conf:/etc/nginx/nginx.conf:ro
      - ./nginx/upstream.conf:/etc/nginx/upstream.conf:ro
    depends_on: [app1, app2]
  redis:
    image: redis:7
    # appendonly: an acknowledged answer survives a restart of Redis itself
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "everysec"]
    volumes: [redis-data:/data]
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: rdl
      POSTGRES_PASSWORD: ${RDL_DB_PASSWORD:-change-me}
      POSTGRES_DB: rdl
    volumes: [pg-data:/var/lib/postgresql/data]
  app1: &app
    build: {context: .., dockerfile: deploy/Dockerfile}
    # Redis: each browser's state and the lecture's live traffic; PostgreSQL (--db):
    # polls, answers and lesson progress, the records kept for the course.
    command: ["--host", "0.0.0.0", "--port", "8080", "--redis", "redis://redis:6379/0",
              "--db", "postgresql://rdl:${RDL_DB_PASSWORD:-change-me}@postgres:5432/rdl",
              "--public-host", "${RDL_PUBLIC_HOST:-localhost}"]
    depends_on: [redis, postgres]
  app2: *app
volumes:
  redis-data: {}
  pg-data: {}
