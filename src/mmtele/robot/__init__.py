"""The robot side: controller (:mod:`~mmtele.robot.controller`), input gate
(:mod:`~mmtele.robot.gate`), filters and estimators (:mod:`~mmtele.robot.processing`), and the
side's bundle and steps (:mod:`~mmtele.robot.side`)."""
