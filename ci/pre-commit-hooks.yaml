# For the pre-commit framework (https://pre-commit.com): reference this repository and hook id.
- id: furpipe-validate
  name: furpipe validate
  entry: furpipe validate
  language: python
  files: \.(usd|usda|usdc|usdz)$
