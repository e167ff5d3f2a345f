"""The paper-shaped results table's spec (docs/results/table.toml): which experiment folder's
committed records fill each (method, benchmark) cell, and the paper's own figures beside them
(Song & Schneider, Table "Reward and Mean Failure Rate of Trained Agents", mean ± standard
error over seeds: 10 per benchmark, 3 on the BipedalWalkers)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator

from schemas.benchmark import BenchmarkId


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class PaperFigure(_Strict):
    """One cell of the paper's table: a mean ± standard error over its seeds."""

    mean: float
    stderr: float | None = Field(None, ge=0, description="None: the paper gives none.")


class PaperCell(_Strict):
    """The paper's failure rate (%) and reward of one method on one benchmark."""

    failure_rate: PaperFigure = Field(description="Percent of test scenarios failed.")
    reward: PaperFigure | None = None
    seeds: int | None = Field(None, ge=1, description="None: the paper does not say.")


class TableCell(_Strict):
    """One cell we fill: a row of an experiment folder's comparison, on its benchmark."""

    method: str = Field(description="The table's row: a registered method id.")
    experiment: str = Field(description="A folder under docs/results with spec.toml and runs/.")
    row: str | None = Field(None, description="The spec's row label (default: the method).")
    note: str = Field("", description="What a reader must know about this cell (a deviation).")

    @property
    def label(self) -> str:
        return self.row or self.method


class TableSpec(_Strict):
    """The table: its rows and columns in order, the cells we fill, and the paper's figures."""

    methods: list[str] = Field(min_length=1, description="Row order (registered method ids).")
    benchmarks: list[BenchmarkId] = Field(min_length=1, description="Column order.")
    cells: list[TableCell] = Field(default_factory=list)
    paper: dict[str, dict[str, PaperCell]] = Field(
        default_factory=dict, description="The paper's cells: method -> benchmark -> figures."
    )

    @model_validator(mode="after")
    def _cells_in_the_table(self) -> TableSpec:
        for cell in self.cells:
            if cell.method not in self.methods:
                raise ValueError(f"cells: method {cell.method!r} is not a row of the table")
        for method, row in self.paper.items():
            if method not in self.methods:
                raise ValueError(f"paper: method {method!r} is not a row of the table")
            for benchmark in row:
                if benchmark not in self.benchmarks:
                    raise ValueError(f"paper.{method}: {benchmark!r} is not a column")
        return self
