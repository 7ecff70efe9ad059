# The experiment server with PostgreSQL.
#   export VTLAB_DB_PASSWORD=$(python -c 'import secrets; print(secrets.token_urlsafe(24))')
#   VTLAB_ADMIN_TOKEN=$(python -c 'import secrets; print(secrets.token_urlsafe(32))') docker compose up --build
# then open http://localhost:8000/ (participants) and http://localhost:8000/admin (experimenter).
# Without VTLAB_ADMIN_TOKEN the server generates a token and prints it once in its log.
services:
  db:
    image: postgres:16
    environment:
      POSTGRES_USER: vtlab
      POSTGRES_PASSWORD: ${VTLAB_DB_PASSWORD:?set VTLAB_DB_PASSWORD to a password for the bundled PostgreSQL}
      POSTGRES_DB: vtlab
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U vtlab -d vtlab"]
      interval: 2s
      timeout: 5s
      retries: 30

  app:
    build: .
    depends_on:
      db:
        condition: service_healthy
    environment:
      VTLAB_DATABASE_URL: postgresql+psycopg://vtlab:${VTLAB_DB_PASSWORD}@db:5432/vtlab
      VTLAB_ADMIN_TOKEN: ${VTLAB_ADMIN_TOKEN:-}
      # VTLAB_EXPERIMENT: /app/levels/experiments/demo.yaml
    ports:
      - "8000:8000"
    # `vtlab serve` runs the migrations, then serves; restart on failure keeps it up if the db restarts
    restart: on-failure
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health')"]
      interval: 10s
      timeout: 5s
      retries: 3

volumes:
  pgdata:
