"""Trial-by-trial replay of logged sessions against the model (``vtlab analysis sessions``).

Before each of a participant's placements on a level, the model's memory holds exactly that
participant's earlier real outcomes there; the model's predictive distribution over the next
placement is evaluated at the placement actually made (log-likelihood and percentile).

    from analysis.attempts import read_human
    from analysis.sessions.run import replay_sessions
    from analysis.sessions.summary import participants_markdown
    result = replay_sessions(read_human("attempts.csv"), levels, ["full", "guess", "prior"], workers=2)
    print(participants_markdown(result.scores, result.variants))   # the per-participant table
"""
