"""The names of the files a plan writes into its directory."""

PLAN_JSON = "plan.json"
PLAN_CSV = "plan.csv"
RECOMMENDED = "recommended.yaml"
DISTRIBUTIONS_PNG = "distributions.png"
PATHS_PNG = "paths.png"
CACHE_DIR = "cache"
