"""Scoring policies: the metrics of an episode from its ``info`` records, and the seed-paired evaluation."""
