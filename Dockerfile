# ignav: installs the package as the README does and runs the main job (the quickstart).
#   docker build -t ignav .                          # CPU torch (the default, a small image)
#   docker build --build-arg TORCH=cuda -t ignav:gpu .   # PyPI's torch, the CUDA build (several GB)
# (`podman build` takes the same arguments.) Run the GPU image with the host's GPUs:
# `docker run --gpus all ignav:gpu python -m ignav.train trainer=gpu`.
FROM python:3.11-slim

# cpu: torch from PyTorch's CPU wheel index first, at pyproject.toml's pinned version, so that the
# install below keeps it; cuda: the pinned torch from PyPI, which is the CUDA build.
ARG TORCH=cpu
ENV PIP_NO_CACHE_DIR=1 \
    WANDB_MODE=offline \
    MPLBACKEND=Agg \
    PYTHONUNBUFFERED=1

WORKDIR /ignav
COPY pyproject.toml README.md ./
COPY ignav ./ignav
COPY conf ./conf
COPY tests ./tests
RUN set -eu; \
    torch_pin=$(grep -o '"torch==[^"]*"' pyproject.toml | tr -d '"'); \
    case "$TORCH" in \
      cpu) pip install "$torch_pin" --index-url https://download.pytorch.org/whl/cpu ;; \
      cuda) ;; \
      *) echo "error: --build-arg TORCH=$TORCH: choose cpu (the default) or cuda" >&2; exit 2 ;; \
    esac; \
    pip install -e ".[dev]"

# Data, checkpoints and run directories land here; mount a volume to keep them.
VOLUME ["/ignav/data", "/ignav/outputs"]
CMD ["python", "-m", "ignav.train"]
