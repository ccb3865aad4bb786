# ignav on CPU: installs the package as the README does and runs the main job (the quickstart).
FROM python:3.11-slim

# Set PIP_EXTRA_INDEX_URL at build time to a CPU-only PyTorch wheel index for a much smaller image.
ARG PIP_EXTRA_INDEX_URL=""
ENV PIP_EXTRA_INDEX_URL=${PIP_EXTRA_INDEX_URL} \
    PIP_NO_CACHE_DIR=1 \
    WANDB_MODE=offline \
    MPLBACKEND=Agg \
    PYTHONUNBUFFERED=1

WORKDIR /ignav
COPY pyproject.toml README.md ./
COPY ignav ./ignav
COPY conf ./conf
COPY tests ./tests
RUN pip install -e ".[dev]"

# Data, checkpoints and run directories land here; mount a volume to keep them.
VOLUME ["/ignav/data", "/ignav/outputs"]
CMD ["python", "-m", "ignav.train"]
