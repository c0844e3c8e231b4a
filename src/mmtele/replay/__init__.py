"""Offline replay: a recording's measurements through the robot side
(:mod:`~mmtele.replay.replayer`), and the estimators beside a run (:mod:`~mmtele.replay.beside`)."""
