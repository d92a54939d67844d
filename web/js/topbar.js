// The top bar, one template for every page but the experiment runner (whose bar shows the
// experiment and no links away from it): the brand, the pages' nav, the server badge
// (#server-state) and, on the experimenter's pages, the admin-key box (#admin-key-box, which
// ui.js adminKeyBox fills). A page writes only
//   <header class="topbar" data-page="runs"></header>
//   <script src="js/topbar.js"></script>
// data-page names the page (the nav marks its own entry aria-current="page"); data-admin-key (no
// value) adds the admin-key box. A classic script, not a module, and right after the header: it
// runs while the page is parsed, so the bar is there at the first paint and before any page
// module looks its elements up by id, as when every page wrote it out.
'use strict';
{
  const NAV = [['teleop', 'Teleoperation'], ['runs', 'Runs'], ['experiments', 'Experiments']];
  for (const header of document.querySelectorAll('header.topbar[data-page]')) {
    const page = header.dataset.page;
    const links = NAV.map(([name, label]) =>
      `<a href="${name}.html"${name === page ? ' aria-current="page"' : ''}>${label}</a>`).join('\n      ');
    header.innerHTML = `
    <a class="brand" href="index.html">rov<span>lab</span></a>
    <nav aria-label="Pages">
      ${links}
    </nav>
    <span class="server-state" id="server-state" aria-live="polite">checking server…</span>
    ${'adminKey' in header.dataset ? '<details class="admin-key" id="admin-key-box"></details>' : ''}
  `;
  }
}
