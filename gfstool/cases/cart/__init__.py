"""The two-cart case of thesis chapter 2 (``case: cart``): ``model`` (the compiled plant, its metrics and cost),
``study`` (the ``Case`` the commands call), ``plots`` (figs 2.5-2.10). docs/cart.md."""

from gfstool.cases.cart.model import (CartCase, CartCaseSpec, CartCostSpec, cart_trajectory, evaluate_cart,
                                      load_cart_case, rigid_body_limit)
from gfstool.cases.cart.study import CaseSpec, CartProblem, CartStudyCase, load_case

__all__ = ["CartCase", "CartCaseSpec", "CartCostSpec", "CartProblem", "CartStudyCase", "CaseSpec",
           "cart_trajectory", "evaluate_cart", "load_cart_case", "load_case", "rigid_body_limit"]
