backend: csv              # metrics.csv only (always written)
