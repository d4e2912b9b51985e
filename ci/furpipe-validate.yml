# A ready GitHub Actions workflow: validate every fur asset a push or pull request touches.
# Copy to .github/workflows/ in the repository that holds your assets.
name: furpipe validate
on:
  push:
    paths: ["**/*.usd", "**/*.usda", "**/*.usdc", "**/*.usdz", "**/*.exr"]
  pull_request:
    paths: ["**/*.usd", "**/*.usda", "**/*.usdc", "**/*.usdz", "**/*.exr"]
jobs:
  validate:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
        with:
          fetch-depth: 0
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Install furpipe
        run: pip install furpipe   # or your own mirror of it
      - name: Validate changed assets
        run: |
          base="${{ github.event.pull_request.base.sha || github.event.before }}"
          files=$(git diff --name-only --diff-filter=ACMR "$base" HEAD -- '*.usd' '*.usda' '*.usdc' '*.usdz' || true)
          [ -n "$files" ] || { echo "no USD files changed"; exit 0; }
          furpipe validate --strict --junit furpipe-validate.xml --json furpipe-validate.json $files
      - name: Keep the report
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: furpipe-validate
          path: furpipe-validate.*
