"""``python3 -m analysis fit``: a runs CSV's response surface (analysis.stats.response_surface.fit_csv) as text,
as JSON, and as the Pareto, parity, residual and contour figures (analysis.report.figures)."""
from __future__ import annotations

import json

from analysis.stats.response_surface import fit_csv, fit_terms, fit_text, quadratic_terms


def fit_files(data: str, response: str = "phi", exclude: str | None = None, alpha: float = 0.1,
              hierarchical: bool = False, terms: str | None = None, eliminate: bool = True,
              json_path: str | None = None, figures: str | None = None, target: float | None = None) -> str:
    """Fit, write the summary to ``json_path`` and the figures into ``figures`` (each None: not written); the
    text to print."""
    fit, _ = fit_csv(data, response, exclude, alpha, hierarchical, terms, eliminate)
    lines = [fit_text(fit)]
    if json_path:
        out = fit.to_dict()
        out.update({"alpha": alpha, "hierarchical": bool(hierarchical), "data": data})
        with open(json_path, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2)
    if figures:
        from analysis.report.figures import write_all
        full = fit_terms(fit.data, quadratic_terms(fit.factors), fit.response, factors=fit.factors) \
            if fit.n > len(quadratic_terms(fit.factors)) + 1 else None
        lines += [f"wrote {p}" for p in write_all(fit, figures, target, pareto_fit=full, alpha=alpha)]
    return "\n".join(lines)
