#!/usr/bin/env node
// Replays a Campata session log through a registration estimator (see src/replay/cli.ts).
// Runs the TypeScript sources through tsx's loader, so it works after `npm ci` with no build step.
import { tsImport } from 'tsx/esm/api';

const cli = await tsImport('../src/replay/cli.ts', import.meta.url);
process.exitCode = cli.main(process.argv.slice(2));
