# packseq serve in a container; build from the repository root:
#   docker build -f deploy/Dockerfile -t packseq .
FROM python:3.12-slim

WORKDIR /app
COPY pyproject.toml README.md ./
COPY src ./src
# the package is this checkout (not an index release, so nothing to pin here); its dependencies' ranges are
# pyproject.toml's
# hadolint ignore=DL3013
RUN pip install --no-cache-dir '.[redis]' \
    && useradd --create-home --uid 10001 packseq

# numeric, so that the host and Kubernetes' runAsNonRoot can check it is not root
USER 10001
EXPOSE 8000
HEALTHCHECK --interval=10s --timeout=3s --retries=3 \
    CMD ["python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=2)"]
# the token comes from PACKSEQ_TOKEN; the model file from shared storage mounted at /models
ENTRYPOINT ["packseq", "serve", "--host", "0.0.0.0", "--port", "8000"]
CMD ["--model", "/models/model.json", "--sessions", "redis://redis:6379/0", "--workers", "2"]
