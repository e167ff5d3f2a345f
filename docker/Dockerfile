# The genetic-curriculum image: the package (CPU torch), its CLI, and the Prefect and MLflow
# servers at the project's own versions — one image for servers, worker and trainer, so their
# versions cannot drift apart. Nothing is installed when a container starts.
#   docker build -f docker/Dockerfile -t genetic-curriculum:local .
FROM python:3.11-slim
RUN apt-get update && apt-get install -y --no-install-recommends swig build-essential \
    && rm -rf /var/lib/apt/lists/*
RUN useradd --create-home --uid 10001 gcurriculum
WORKDIR /app
RUN pip install --no-cache-dir torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu
COPY pyproject.toml README.md ./
COPY gc_lib gc_lib
COPY schemas schemas
COPY tasks tasks
COPY flows flows
COPY gcurriculum gcurriculum
COPY stack stack
COPY experiments experiments
RUN pip install --no-cache-dir ".[stack]"
USER gcurriculum
# the named volumes start as these folders, owned by the user (an absent one would be root's)
RUN mkdir -p /home/gcurriculum/mlartifacts /home/gcurriculum/runs
WORKDIR /home/gcurriculum
ENTRYPOINT ["gcurriculum"]
CMD ["--help"]
