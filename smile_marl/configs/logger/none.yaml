backend: none             # no extra logger (metrics.csv is still written)
