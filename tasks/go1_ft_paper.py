"""go1_ft_paper: go1_ft with Table I's heuristic terms and weights exactly as printed (VHIP angle -0.015, VHIP
acceleration squared -0.01, support-polygon distance -0.01; Sec. III-A.2), so the paper's setting stays one command
away whatever go1_ft's recipe becomes."""

from tasks.go1_ft import with_heuristics

TASK = with_heuristics("go1_ft_paper", "ftnet_paper", "go1_ft, heuristics: Table I as printed")
