# Lab deployment: PostgreSQL, Redis, the api, the 3D review viewer, a CPU worker; a GPU worker with the "gpu"
# profile.
#   POSTGRES_PASSWORD=... docker compose up -d --build          (or docker-compose, 1.29 or later)
#   ANATOMOCAP_DETECT_QUEUE=gpu POSTGRES_PASSWORD=... docker compose --profile gpu up -d
#       (adds the detection worker on queue gpu; without it, detection from video runs on the cpu worker)
# The project is named after this folder (add -p NAME to choose another); the file has no top-level `name`
# so that Debian's docker-compose 1.29 reads it as well as the Compose plugin does.
# The database is migrated at start ("migrate" runs first; the api, the viewer and the workers wait for it).
# Uploads and results live in the "data" volume that the api, the viewer and the workers share; the secret key
# that signs session cookies is generated there on first start unless ANATOMOCAP_SECRET_KEY is set (the
# viewer checks the same cookies with it).
# The image is built in two stages (Dockerfile): the review front end (frontend/dist) is built with Node
# and served by the api at http://HOST:8000/. The 3D viewer (`anatomocap viewer`) is a service of its own on
# port 8001 of the same host: the review page embeds it, the browser opens its websocket with the api's
# session cookie, and the api drives it through the database (ANATOMOCAP_VIEWER_PORT tells the api where it
# is), so more api processes (behind a proxy on port 8000) can serve the review pages with one viewer.
# The api believes no X-Forwarded-For (--no-proxy-headers: the login limits count the TCP peer); behind a
# reverse proxy, name it in ANATOMOCAP_TRUSTED_PROXIES (addresses or CIDR networks, e.g. 172.18.0.0/16).
x-app: &app
  build: .
  image: anatomocap:latest
  environment:
    ANATOMOCAP_DATABASE_URL: postgresql+psycopg://anatomocap:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}@postgres:5432/anatomocap
    ANATOMOCAP_BROKER_URL: redis://redis:6379/0
    ANATOMOCAP_DATA_DIR: /data
    ANATOMOCAP_DETECT_QUEUE: ${ANATOMOCAP_DETECT_QUEUE:-cpu}
    ANATOMOCAP_VIEWER_PORT: "8001"
    ANATOMOCAP_TRUSTED_PROXIES: ${ANATOMOCAP_TRUSTED_PROXIES:-}
  volumes:
    - data:/data
  restart: unless-stopped

x-ready: &ready
  migrate:
    condition: service_completed_successfully
  redis:
    condition: service_healthy

services:
  migrate:
    <<: *app
    command: ["alembic", "upgrade", "head"]
    restart: "no"
    depends_on:
      postgres:
        condition: service_healthy

  api:
    <<: *app
    command: ["uvicorn", "--factory", "anatomocap.api.app:asgi_app", "--host", "0.0.0.0", "--port", "8000",
              "--no-server-header", "--no-proxy-headers"]
    ports:
      - "8000:8000"
    depends_on: *ready
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/v1/health')"]
      interval: 10s
      timeout: 5s
      retries: 5

  viewer:
    <<: *app
    command: ["anatomocap", "viewer", "--host", "0.0.0.0", "--port", "8001"]
    ports:
      - "8001:8001"
    depends_on:
      migrate:
        condition: service_completed_successfully
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8001/')"]
      interval: 10s
      timeout: 5s
      retries: 5

  worker:
    <<: *app
    command: ["celery", "-A", "anatomocap_workers.app", "worker", "--queues", "cpu", "--pool", "prefork",
              "--concurrency", "2", "--loglevel", "INFO", "--without-gossip", "--without-mingle",
              "--without-heartbeat", "--hostname", "cpu@%h"]
    depends_on: *ready
    stop_grace_period: 60s

  worker-gpu:
    <<: *app
    profiles: ["gpu"]
    command: ["celery", "-A", "anatomocap_workers.app", "worker", "--queues", "gpu", "--pool", "prefork",
              "--concurrency", "1", "--loglevel", "INFO", "--without-gossip", "--without-mingle",
              "--without-heartbeat", "--hostname", "gpu@%h"]
    depends_on: *ready
    stop_grace_period: 60s
    deploy:
      resources:
        reservations:
          devices:
            - driver: nvidia
              count: 1
              capabilities: [gpu]

  postgres:
    image: postgres:16
    environment:
      POSTGRES_DB: anatomocap
      POSTGRES_USER: anatomocap
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}
    volumes:
      - postgres:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "anatomocap", "-d", "anatomocap"]
      interval: 5s
      timeout: 5s
      retries: 10
    restart: unless-stopped

  redis:
    image: redis:7
    command: ["redis-server", "--appendonly", "yes"]
    volumes:
      - redis:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 5s
      retries: 10
    restart: unless-stopped

volumes:
  data:
  postgres:
  redis:
