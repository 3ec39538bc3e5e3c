"""NLP solvers: Ipopt through CasADi with exact derivatives."""
