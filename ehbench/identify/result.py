"""The result of an identification: estimates with standard errors, per-record fits, the
spool used, and the controller model it gives."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from scipy.stats import norm

from ehbench.control.model import PlantModel
from ehbench.identify.estimate import ChirpFit, Row
from ehbench.identify.schema import IdentifySpec


@dataclass(frozen=True, eq=False)
class IdentifyResult:
    """Estimates with standard errors, the per-record fits (residuals), the spool used
    (f_n [Hz], zeta) and the spec that produced them."""

    spec: IdentifySpec
    rows: tuple[Row, ...]
    fits: tuple[ChirpFit, ...] = field(repr=False)
    spool: tuple[float, float] = (math.nan, math.nan)

    def row(self, name: str) -> Row:
        """The row called ``name`` (``beta_e``, ``Cv1``, ``C_L``, ...)."""
        for r in self.rows:
            if r.name == name:
                return r
        raise KeyError(name)

    @property
    def z(self) -> float:
        """Normal quantile of the two-sided confidence level."""
        return float(norm.ppf(0.5 + self.spec.analysis.confidence / 2))

    def model(self, base: PlantModel | None = None) -> PlantModel:
        """The controller's beliefs with the identified beta_e, Cv and C_L."""
        return dataclasses.replace(
            base or PlantModel(),
            beta_e=self.row("beta_e").value,
            Cv=self.row("Cv").value,
            C_L=self.row("C_L").value,
        )
