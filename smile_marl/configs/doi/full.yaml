# Every joint sees every joint (the centralised input).
method: full
kwargs: {}
