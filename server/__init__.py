"""The vtlab experiment server: participant sessions, the authoritative simulation of every placement,
a durable attempt log and experimenter exports. ``server.main.create_app()`` builds the FastAPI app.
"""
