"""go1_ft_gcpo: go1_ft with the heuristic variant "gcpo" of Sec. IV-E, GCPO [25]: recovery encouraged by a ||ZMP - COM|| penalty."""

from tasks.go1_ft import with_heuristics

TASK = with_heuristics("go1_ft_gcpo", "gcpo", "go1_ft, heuristics: gcpo")
