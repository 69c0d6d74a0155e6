"""go1_ft_acdr: go1_ft with the heuristic variant "acdr" of Sec. IV-E, ACDR [8]: a constant penalty while a fault is active."""

from tasks.go1_ft import with_heuristics

TASK = with_heuristics("go1_ft_acdr", "acdr", "go1_ft, heuristics: acdr")
