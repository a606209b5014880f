/**
 * The header every page of the scene browser shares: the brand, the links to the other pages
 * (the scenes page, the SPARQL console, the inspector's AR page, the field receiver page, the API
 * documentation) and the sign-in form, built here once rather than repeated in each HTML file.
 */

import { h } from './dom.ts';
import { t, type BrowserTextKey } from './text.ts';

export type PageName = 'scenes' | 'scene' | 'sparql';

const LINKS: [string, BrowserTextKey, PageName | null][] = [
  ['/', 'nav.scenes', 'scenes'],
  ['/sparql', 'nav.sparql', 'sparql'],
  ['/ar', 'nav.ar', null],
  ['/receiver', 'nav.receiver', null],
  ['/api/docs', 'nav.api', null],
];

/** Fills `root` (the page's `<header>`) and returns the sign-in element for `SignIn`. */
export function mountTopBar(root: HTMLElement, current: PageName): HTMLElement {
  const brand = h('a', { className: 'brand', attrs: { href: '/' } }, [
    h('img', { attrs: { src: '/icons/icon.svg', alt: '', width: '28', height: '28' } }),
    h('span', { text: t('app.title') }),
  ]);
  const nav = h('nav', { className: 'pages' }, LINKS.map(([href, key, page]) => {
    const a = h('a', { text: t(key), attrs: { href } });
    if (page === current) a.setAttribute('aria-current', 'page');
    return a;
  }));
  const name = h('input', { attrs: { name: 'name', required: '', autocomplete: 'username', autocapitalize: 'none', spellcheck: 'false', placeholder: t('signin.name'), 'aria-label': t('signin.name') } });
  const password = h('input', { attrs: { name: 'password', type: 'password', required: '', autocomplete: 'current-password', placeholder: t('signin.password'), 'aria-label': t('signin.password') } });
  const signIn = h('div', { className: 'signin', attrs: { id: 'signin' } }, [
    h('span', { dataset: { role: 'user' } }),
    h('form', {}, [name, password, h('button', { text: t('signin.submit'), attrs: { type: 'submit' } })]),
    h('button', { text: t('signin.signout'), attrs: { type: 'button', 'data-action': 'signout' } }),
  ]);
  root.classList.add('topbar');
  root.replaceChildren(brand, nav, signIn);
  return signIn;
}
