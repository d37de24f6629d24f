"""Case studies: each compiles its YAML section into closed-loop simulations and costs."""
