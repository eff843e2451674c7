# Sourced by the scripts: install the front end's npm packages from the lockfile when they are missing or
# older than it, and build frontend/dist when it is missing or older than its sources.
frontend_packages() {
  if [ ! -d node_modules ] || [ package-lock.json -nt node_modules/.package-lock.json ]; then
    PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund
  fi
}

frontend_build() {
  if [ ! -f frontend/dist/index.html ] || [ -n "$(find frontend/src frontend/index.html frontend/vite.config.ts \
       package-lock.json -newer frontend/dist/index.html -print -quit)" ]; then
    frontend_packages
    npm run build --workspace frontend
  fi
}
