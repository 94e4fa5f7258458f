// Renders the bundle's App (its exports are globals of the page) with settings and layout
// storage held in memory: nothing is read from or kept in the browser's storage, so every
// test starts from the same app. The layout is the one make test-browser was given (layout.json).
"use strict";

class MemoryAppConfiguration {
  constructor(values) {
    this.values = new Map(Object.entries(values));
    this.listeners = new Map();
  }
  get(key) {
    return this.values.get(key);
  }
  async set(key, value) {
    this.values.set(key, value);
    for (const listener of this.listeners.get(key) ?? []) {
      listener(value);
    }
  }
  addChangeListener(key, listener) {
    this.listeners.set(key, [...(this.listeners.get(key) ?? []), listener]);
  }
  removeChangeListener(key, listener) {
    this.listeners.set(key, (this.listeners.get(key) ?? []).filter((l) => l !== listener));
  }
}

// One layout, kept as the app edits it (a panel's settings are saved as it runs).
class OneLayoutStorage {
  constructor(layout) {
    this.layout = layout;
  }
  async list(_namespace) {
    return [this.layout];
  }
  async get(_namespace, id) {
    return id === this.layout.id ? this.layout : undefined;
  }
  async put(_namespace, layout) {
    this.layout = layout;
    return layout;
  }
  async delete(_namespace, _id) {}
  async importLayouts(_params) {}
  async migrateUnnamespacedLayouts(_namespace) {}
}

async function main() {
  await initI18n();
  const data = await (await fetch("layout.json")).json();
  const layout = {
    id: "isac",
    name: "isac-uav",
    permission: "CREATOR_WRITE",
    baseline: { data, savedAt: undefined },
    working: undefined,
    syncInfo: undefined,
  };
  // The app takes the layout from the page's own address (and from its deep links).
  const url = new URL(window.location.href);
  url.searchParams.set("layoutId", layout.id);
  window.history.replaceState(null, "", url.href);
  const settings = new MemoryAppConfiguration({
    [AppSetting.LAUNCH_PREFERENCE]: "web",
    [AppSetting.SHOW_OPEN_DIALOG_ON_STARTUP]: false,
    [AppSetting.TELEMETRY_ENABLED]: false,
    [AppSetting.CRASH_REPORTING_ENABLED]: false,
    [AppSetting.UPDATES_ENABLED]: false,
    [AppSetting.HIDE_SIGN_IN_PROMPT]: true,
  });
  ReactDOM.render(
    React.createElement(App, {
      deepLinks: [url.href],
      dataSources: [new FoxgloveWebSocketDataSourceFactory(), new RemoteDataSourceFactory()],
      appConfiguration: settings,
      layoutStorage: new OneLayoutStorage(layout),
      extensionLoaders: [],
      enableLaunchPreferenceScreen: false,
    }),
    document.getElementById("root"),
  );
}

main().catch((error) => {
  document.body.setAttribute("data-host-error", String(error));
  console.error(error);
});
