"""Evaluation: the GRU and ST-GCN evaluators, the paper's metrics, the 20-replication protocol, reports."""
