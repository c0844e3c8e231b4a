"""The operator side: open-loop rendering (:mod:`~mmtele.operator.render`), passive rendering
through a proxy (:mod:`~mmtele.operator.coupling`), safety (:mod:`~mmtele.operator.safety`), and
the side's bundle and steps (:mod:`~mmtele.operator.side`)."""
