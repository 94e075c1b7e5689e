"""fahv-analysis: analysis and verification of the robust adaptive DSC flight control of a
flexible air-breathing hypersonic vehicle (Zong, Wang, Tian, Su, Nonlinear Dyn. 2014).

See ``SPEC.md`` of the project for the model, the controller, the scenarios, the claims and
the errata of the paper that this package implements.
"""

__version__ = "0.1.0"
