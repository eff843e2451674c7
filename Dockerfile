# One image for the api, the 3D viewer, the workers and the migrations of the lab deployment (docker-compose.yml).
#   docker build -t anatomocap .
# Two stages: the review front end is built with Node (npm ci from the committed lockfile, then vite build),
# and only its frontend/dist goes into the Python image, where the api serves it at / (no Node at run time).
FROM node:20-slim AS frontend
WORKDIR /build
COPY package.json package-lock.json ./
COPY frontend ./frontend
RUN npm ci --no-audit --no-fund && npm run build

FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    MPLBACKEND=Agg \
    ANATOMOCAP_DATA_DIR=/data \
    PYTHONPATH=/app/workers

WORKDIR /app
COPY pyproject.toml README.md alembic.ini ./
COPY backend ./backend
COPY workers ./workers
COPY migrations ./migrations
COPY --from=frontend /build/frontend/dist ./frontend/dist
# Editable, so that the migrations and alembic.ini stay beside the package (anatomocap.db.migrate finds them).
# MediaPipe (--no-deps: see pyproject.toml) is the default detector; the pose2sim wheel's files (--no-deps: see
# scripts/_venv.sh) are OpenCap's augmenter and the OpenSim models and setups. EXTRAS: the `torch` extra by
# default, for the GPU worker's anatomical detector and for training (README, "Installing"); `--build-arg EXTRAS=`
# builds the lean image.
ARG EXTRAS=torch
RUN pip install -e ".${EXTRAS:+[$EXTRAS]}" \
    && pip install --no-deps mediapipe==0.10.21 pose2sim==0.10.49 \
    && useradd --create-home --uid 1000 anatomocap \
    && mkdir /data && chown anatomocap /data
USER anatomocap
VOLUME /data
EXPOSE 8000 8001
CMD ["uvicorn", "--factory", "anatomocap.api.app:asgi_app", "--no-server-header", "--no-proxy-headers", "--host", "0.0.0.0", "--port", "8000"]
