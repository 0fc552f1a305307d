"""Example task plugin over a stock gymnasium env (``InvertedDoublePendulum-v5``)."""
