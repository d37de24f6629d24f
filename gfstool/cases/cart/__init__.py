"""The two-cart case of thesis chapter 2 (``case: cart``), docs/cart.md: ``spec`` (``CartSpec``, the YAML
schema), ``model`` (``CartModel``: the compiled plant, its metrics and cost), ``study`` (``CartStudy``, the
``Case`` the commands call), ``plots`` (figs 2.5-2.10). The case registry (``gfstool.experiment.CASES``)
reads ``CaseSpec`` and ``load_case`` from here."""

from gfstool.cases.cart.model import CartModel, cart_trajectory, evaluate_cart, load_cart_case, rigid_body_limit
from gfstool.cases.cart.spec import CartCostSpec, CartModelSpec, CartSpec
from gfstool.cases.cart.study import CartProblem, CartStudy, load_case

CaseSpec = CartSpec  # the name the case registry reads

__all__ = ["CartCostSpec", "CartModel", "CartModelSpec", "CartProblem", "CartSpec", "CartStudy", "CaseSpec",
           "cart_trajectory", "evaluate_cart", "load_cart_case", "load_case", "rigid_body_limit"]
