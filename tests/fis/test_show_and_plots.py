"""`gfstool show` and the partition plots draw every MF type (the curves are the registry's memberships)."""

from __future__ import annotations

import numpy as np
from typer.testing import CliRunner

from gfstool.cli.main import app
from gfstool.fis import registry as REG
from gfstool.plotting.fis_plots import _mf_curves, partitions_figure
from gfstool.spec.fis import FisSpec

TERMS = [{"name": "S", "sshape": [2, 6]}, {"name": "Z", "zshape": [2, 6]}, {"name": "Pi", "pishape": [1, 3, 5, 8]},
         {"name": "G2", "gauss2": [1, 3, 0.5, 6]}, {"name": "D", "discrete": [0, 0, 2, 1, 5, 0.2, 9, 0.5, 10, 0]},
         {"name": "Co", "cosine": [5, 4]}, {"name": "Sp", "spike": [5, 8]}, {"name": "R", "ramp": [8, 2]},
         {"name": "Cc", "concave": [4, 6]}, {"name": "Re", "rectangle": [3, 4]}, {"name": "Bi", "binary": [5, 10]},
         {"name": "Ds", "dsigmoid": [2, 3, 2, 7]}, {"name": "Ps", "psigmoid": [2, 3, -2, 7]},
         {"name": "Sd", "sigdiff": [3, 2, 2, 7]}]
FIS = {"name": "allmf", "type": "hybrid",
       "inputs": [{"name": "x", "range": [0, 10], "terms": TERMS}],
       "outputs": [{"name": "u", "range": [0, 1], "defuzzification": "wtaver",
                    "terms": [{"name": "Lo", "ramp": [1, 0]}, {"name": "Hi", "ramp": [0, 1]}]},
                   {"name": "w", "range": [0, 1], "defuzzification": "wtsum",
                    "terms": [{"name": "K", "constant": [0.3]}]}],
       "rules": ["if x is S then u is Hi and w is K", "if x is Z then u is Lo", "if u is Hi then w is K"]}


def test_partition_curves_are_the_registry_memberships():
    spec = FisSpec.model_validate(FIS)
    x, curves = _mf_curves(spec.inputs[0])
    assert [n for n, _ in curves] == [t["name"] for t in TERMS]
    for t, (_, mu) in zip(spec.inputs[0].terms, curves):
        want = [REG.BY_NAME[t.type].ref(list(t.params), float(v)) for v in x]
        np.testing.assert_allclose(mu, want, rtol=0, atol=1e-12, err_msg=t.type)
    fig = partitions_figure([spec])
    assert len(fig.axes) == 3  # x, u, w (the constant drawn as a spike)


def test_show_lists_every_type_and_the_chained_rule(tmp_path):
    import yaml

    path = tmp_path / "all.yaml"
    path.write_text(yaml.safe_dump(FIS))
    res = CliRunner().invoke(app, ["show", str(path)], env={"COLUMNS": "200"})
    assert res.exit_code == 0, res.output
    for t in TERMS:
        assert next(iter(k for k in t if k != "name")) in res.output
    assert "if u is Hi then w is K" in res.output
    assert "output (tsukamoto, wtaver, max)" in res.output and "output (sugeno, wtsum, max)" in res.output
