"""The FastAPI app: wiring only (settings, database, simulator, routers, error handlers, static files)."""

from __future__ import annotations

import secrets
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import anyio.to_thread
from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from server.config import Settings, get_settings
from server.context import AppContext, Clock, SystemClock
from server.db import is_sqlite, make_engine, read_sessionmaker, write_sessionmaker
from server.errors import BodyLimit, install_error_handlers
from server.experiment import Experiment, load_experiment
from server.limits import limiter_for
from server.predictions import Predictor
from server.routes import admin, dashboard, events, export, pages, placements, predictions, results, sessions
from server.routes import experiment as experiment_routes
from server.security import SecurityHeaders
from server.services.predictions import release_leases
from server.simulator import Simulator


def create_app(
    settings: Settings | None = None,
    *,
    experiment: Experiment | None = None,
    simulator: Simulator | None = None,
    clock: Clock | None = None,
    predictor: Predictor | None = None,
) -> FastAPI:
    """Build the app. The database must already be migrated (``vtlab serve`` does that first).

    A simulator passed in is shared and not closed by the app (tests reuse one pool); otherwise the app
    starts its own pool of ``settings.workers`` processes and stops it on shutdown. The same holds for the
    prediction worker (``predictor``), which an app of its own starts only on the first prediction request.
    """
    settings = settings or get_settings()
    exp = experiment or load_experiment(settings.experiment, settings.levels_dir)
    pool = {} if is_sqlite(settings.database_url) else {"pool_size": settings.db_pool_size,
                                                         "max_overflow": settings.db_max_overflow}
    engine = make_engine(settings.database_url, **pool)
    token = settings.admin_token.get_secret_value() if settings.admin_token else secrets.token_urlsafe(32)
    owned = simulator is None
    owns_predictor = predictor is None
    ctx = AppContext(
        settings=settings,
        experiment=exp,
        engine=engine,
        write=write_sessionmaker(engine),
        read=read_sessionmaker(engine),
        simulator=simulator or Simulator(exp.levels.values(), settings.workers, baseline=exp.settings),
        admin_token=token,
        clock=clock or SystemClock(),
        limiter=limiter_for(settings),
        predictor=predictor or Predictor(settings.model_params.split()),
    )

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        # the sync endpoints run in this pool of threads; each waits in it for the database and the simulation
        anyio.to_thread.current_default_thread_limiter().total_tokens = settings.threads
        try:
            yield
        finally:
            if owned:
                ctx.simulator.close()
            if owns_predictor:
                release_leases(ctx)  # its unfinished jobs stop with it: any process may restart them at once
                ctx.predictor.close()
            engine.dispose()

    # the interactive docs load Swagger UI from a CDN, so they are off unless asked for (/openapi.json is always
    # served: it is the machine-readable description, loaded from nowhere)
    docs = "/docs" if settings.api_docs else None
    app = FastAPI(title="vtlab experiment server", version="1", lifespan=lifespan, docs_url=docs, redoc_url=None,
                  description="Participant sessions, authoritative simulation of placements, experimenter exports. "
                  "See docs/api.md.")
    app.state.ctx = ctx
    install_error_handlers(app)
    app.add_middleware(BodyLimit, limit=settings.max_body_bytes)
    app.add_middleware(SecurityHeaders)  # added last: the outermost layer, so every response gets the headers
    for module in (experiment_routes, sessions, placements, results, events, admin, dashboard, export, predictions, pages):
        app.include_router(module.router)
    if settings.static_dir.is_dir():
        app.mount("/static", StaticFiles(directory=settings.static_dir), name="static")
    return app


def app_from_environment() -> FastAPI:
    """(``vtlab serve --processes N``) The app of one server process, from the ``VTLAB_*`` environment, with
    its simulation workers started. The database is already migrated by the command."""
    app = create_app(get_settings())
    app.state.ctx.simulator.warm_up()
    return app
