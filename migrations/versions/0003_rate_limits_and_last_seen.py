"""rate limits in the database (shared by every server process) and sessions.last_seen_at (abandoned sessions)

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-18 09:00:00.000000
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0003'
down_revision: str | None = '0002'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table('rate_limits',
    sa.Column('key', sa.String(length=200), nullable=False),
    sa.Column('tokens', sa.Float(), nullable=False),
    sa.Column('refilled_at', sa.Float(), nullable=False),
    sa.PrimaryKeyConstraint('key', name=op.f('pk_rate_limits'))
    )
    # nullable: SQLite can add such a column in place, where NOT NULL would rebuild the table, which its foreign
    # keys (trials, attempts, events) forbid once sessions exist; the server always sets it
    op.add_column('sessions', sa.Column('last_seen_at', sa.DateTime(timezone=True), nullable=True))
    # sessions recorded before this column: their last known activity (events include reloads and paradata)
    op.execute("UPDATE sessions SET last_seen_at = COALESCE(completed_at, "
               "(SELECT MAX(events.server_time) FROM events WHERE events.session_id = sessions.id), "
               "consent_at, created_at)")


def downgrade() -> None:
    with op.batch_alter_table('sessions') as batch_op:
        batch_op.drop_column('last_seen_at')  # (SQLite: with foreign keys off, as for any table rebuild)
    op.drop_table('rate_limits')
