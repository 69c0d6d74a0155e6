"""go1_ft_noheur: go1_ft with the heuristic variant "none" of Sec. IV-E, the baseline [29]: Table I without the heuristic terms."""

from tasks.go1_ft import with_heuristics

TASK = with_heuristics("go1_ft_noheur", "none", "go1_ft, heuristics: none")
