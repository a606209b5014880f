/**
 * The scene view (`/scenes/{id}` and the other deep links of `browser/links.ts`): the scene's
 * models at their georeferenced places, its photos as frustums and images, the timeline, the
 * inbox, and the panels of a picked element or photo. It wires `browser/` together: sign-in ->
 * `SceneBrowser` (which owns the flow) on the element of this page.
 */

import { ModelLoader } from '../bim/index.ts';
import { BrowserApi } from '../browser/api.ts';
import { el, tell } from '../browser/dom.ts';
import { parseSceneLink } from '../browser/links.ts';
import { SceneBrowser, fetchScene, type SceneData } from '../browser/scene-browser.ts';
import { SignIn } from '../browser/signin.ts';
import { mountTopBar } from '../browser/topbar.ts';
import { applyBrowserText } from '../browser/text.ts';

applyBrowserText();
const api = new BrowserApi();
const message = el<HTMLElement>('#message');
const link = parseSceneLink(location.pathname, location.search);
let browser: SceneBrowser | null = null;
// With a kept token, the parsing worker, web-ifc and the scene's records start while the token is checked.
let loader: ModelLoader | null = api.signedIn ? new ModelLoader({ headers: () => api.headers() }) : null;
loader?.warmUp();
// A refused token is reported by the sign-in; the requests' own failures then go unread.
let prefetched: SceneData | null = api.signedIn && link.sceneId ? fetchScene(api, link.sceneId) : null;

const signIn = new SignIn(mountTopBar(el('#topbar'), 'scene'), api.client, (user, problem) => {
  tell(message, problem ?? '', problem !== null && api.signedIn);
  browser?.dispose();
  browser = null;
  if (!user) {
    prefetched = null; // made with a token that was refused
    loader?.dispose();
    loader = null;
    return;
  }
  browser = new SceneBrowser(api, {
    message,
    sceneName: el('#scene-name'),
    canvas: el<HTMLCanvasElement>('#view'),
    overlay: el('#photo-overlay'),
    compass: el('#compass-rose'),
    viewMessage: el('#view-message'),
    modelList: el<HTMLUListElement>('#model-list'),
    photoCount: el('#photo-count'),
    timeline: el('#timeline'),
    inbox: el('#inbox'),
    sessions: el('#sessions'),
    elementPanel: el('#element-panel'),
    photoPanel: el('#photo-panel'),
    controls: {
      frustums: el<HTMLInputElement>('#show-frustums'),
      images: el<HTMLInputElement>('#show-images'),
      opacity: el<HTMLInputElement>('#photo-opacity'),
      distance: el<HTMLInputElement>('#photo-distance'),
      hidden: el<HTMLInputElement>('#hidden-opacity'),
    },
  }, link, user.role ?? '', loader ?? undefined);
  loader = null; // the browser owns it now
  (window as unknown as { campataScene: SceneBrowser }).campataScene = browser;
  void browser.open(prefetched);
  prefetched = null;
});
void signIn.check();
