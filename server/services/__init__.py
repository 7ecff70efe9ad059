"""Use cases of the server. Each takes the database session as the keyword ``db``; the caller owns the
transaction (routes commit before answering, so nothing is acknowledged before it is durable)."""
