"""The runner's defaults and bounds, in a module light enough for the CLI's parser to import."""

DEFAULT_NOISE_SEEDS = 3
MAX_NOISE_SEEDS = (
    20  # each is one more prediction of the factual sample; 20 pin the floor's spread well enough
)
