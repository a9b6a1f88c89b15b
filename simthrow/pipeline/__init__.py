"""The throw pipeline: a configuration value, :func:`plan` and :func:`run`."""

from simthrow.pipeline.config import DEFAULT_TOLERANCE, ThrowConfig, VideoOptions
from simthrow.pipeline.throw import (
                                        Check,
                                        LandingDecomposition,
                                        ThrowPlan,
                                        ValidationReport,
                                        Verdict,
                                        plan,
                                        run,
                                        validate,
)

__all__ = ["DEFAULT_TOLERANCE", "Check", "LandingDecomposition", "ThrowConfig", "ThrowPlan", "ValidationReport",
           "Verdict", "VideoOptions", "plan", "run", "validate"]
