# vtlab experiment server. Build: docker build -t vtlab .   Run with PostgreSQL: docker compose up
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1
WORKDIR /app

# a C compiler: pip install builds the original engine's contacts (game/original_contacts/src)
RUN apt-get update && apt-get install -y --no-install-recommends gcc libc6-dev && rm -rf /var/lib/apt/lists/*

COPY pyproject.toml setup.py README.md alembic.ini ./
COPY game/ game/
COPY server/ server/
COPY analysis/ analysis/
COPY vtlab/ vtlab/
COPY migrations/ migrations/
COPY levels/ levels/
COPY static/ static/
# editable: the server finds migrations/, levels/ and static/ next to its package, as in a checkout
RUN pip install -e .

RUN useradd --create-home vtlab && mkdir -p /app/var && chown vtlab /app/var
USER vtlab
EXPOSE 8000
# `vtlab serve` applies the migrations before it starts serving
CMD ["vtlab", "serve", "--host", "0.0.0.0", "--port", "8000"]
