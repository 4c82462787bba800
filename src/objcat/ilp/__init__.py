"""The ILP learner: ALEPH's cover loop over a vectorised coverage engine.

Read a problem (``Problem.from_files(stem)`` or ``Problem(background, positives,
negatives, modes, settings)``), learn with ``induce(problem)`` or the scikit-learn style
``RuleClassifier``, and write the theory as Prolog (``Theory.write``).
"""

from typing import TYPE_CHECKING

from objcat.lazy import lazy_exports

if TYPE_CHECKING:
    from objcat.ilp.engine import KnowledgeBase
    from objcat.ilp.estimator import OneVsRestRules, RuleClassifier
    from objcat.ilp.learner import induce, saturate
    from objcat.ilp.problem import Mode, Problem, parse_mode
    from objcat.ilp.settings import Settings
    from objcat.ilp.theory import Rule, Theory, parse_theory, read_theory

__all__ = ["KnowledgeBase", "Mode", "OneVsRestRules", "Problem", "Rule", "RuleClassifier",
           "Settings", "Theory", "induce", "parse_mode", "parse_theory", "read_theory",
           "saturate"]

__getattr__, __dir__ = lazy_exports(__name__, {
    "KnowledgeBase": "objcat.ilp.engine",
    "OneVsRestRules": "objcat.ilp.estimator",
    "RuleClassifier": "objcat.ilp.estimator",
    "induce": "objcat.ilp.learner",
    "saturate": "objcat.ilp.learner",
    "Mode": "objcat.ilp.problem",
    "Problem": "objcat.ilp.problem",
    "Settings": "objcat.ilp.settings",
    "parse_mode": "objcat.ilp.problem",
    "Rule": "objcat.ilp.theory",
    "Theory": "objcat.ilp.theory",
    "parse_theory": "objcat.ilp.theory",
    "read_theory": "objcat.ilp.theory",
})
