/**
 * Registers the service worker (production builds served by the platform only; the Vite dev
 * server has no `/sw.js`) and hands it the files this page loaded before it took control, so the
 * page opens offline after the first visit.
 */

export function registerServiceWorker(): void {
  if (!import.meta.env.PROD || !('serviceWorker' in navigator) || !window.isSecureContext) return;
  void (async () => {
    try {
      // A module worker (sw.ts imports the page's photo upload): Chrome 91, Safari 15, Firefox 147.
      await navigator.serviceWorker.register('/sw.js', { scope: '/', type: 'module' });
      const ready = await navigator.serviceWorker.ready;
      const urls = [location.pathname, ...performance.getEntriesByType('resource').map((e) => e.name)];
      ready.active?.postMessage({ type: 'cache-urls', urls });
    } catch (error) {
      console.warn('offline use is not available:', error);
    }
  })();
}
